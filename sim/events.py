"""Trace -> Outcome: objects, the action object's first collision, the chain event, placements.

Shared by every environment; all geometry goes through the scene's ImageFrame.
"""

from __future__ import annotations

import math

from sim import claims
from sim.coords import ImageFrame
from sim.engine import Collision, Motion, Trace
from sim.labels import WHOLE_SCENE, relative_label, scene_label
from sim.outcome import Action, Event, Outcome, Placement, SceneObject, SimulationStatus
from sim.scene import Body, Circle, Polygon, Scene, ShapeType

# Image coordinates are rounded to this many decimals (1e-4 px): far below any reward's
# resolution, and it keeps float noise (217.60000000000002) out of the JSON.
DECIMALS = 4


def _round(point: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(round(float(v), DECIMALS) for v in point)


def frame_of(scene: Scene) -> ImageFrame:
    """The image frame of a scene's world."""
    return ImageFrame(scene.width, scene.height)


_OBJECTS: dict[tuple[str, str], tuple[SceneObject, ...]] = {}


def scene_objects(scene: Scene) -> tuple[SceneObject, ...]:
    """Initial objects, walls excluded, in image pixels with their scene labels (once per scene)."""
    key = (scene.env, scene.task_id)
    if key not in _OBJECTS:
        _OBJECTS[key] = _scene_objects(scene)
    return _OBJECTS[key]


def _scene_objects(scene: Scene) -> tuple[SceneObject, ...]:
    """What the picture shows: bodies with some part inside the image, each at its visible outline."""
    frame = frame_of(scene)
    out = []
    for body in scene.objects():
        if not _visible(body, scene.width, scene.height):
            continue  # wholly outside the picture: not part of what the VLM is shown
        centre, size = _outline(body)
        x, y = _round(frame.to_image(*centre))
        bbox = _round(frame.bbox_to_image(body.bbox()))
        out.append(
            SceneObject(
                name=body.name, x=x, y=y, size=round(frame.length_to_image(size), DECIMALS), bbox=bbox,
                label=scene_label(x, y), index=body.index,
            )
        )
    return tuple(out)


def _outline(body: Body) -> tuple[tuple[float, float], float]:
    """(centre, size) of a body as seen: its position and PHYRE's `diameter`, except for a jar.

    A jar's position is the middle of its base and its `diameter` a construction parameter, so both
    sit off the drawn jar (a median 23 px from its middle in PHYRE's tasks); what the picture shows
    is the centre of the jar's outline (the middle of its three pieces' extent in the jar's own
    frame, turned with the jar) and its longer side.
    """
    if body.shape_type is not ShapeType.JAR:
        return body.position, body.diameter
    local = [v for shape in body.shapes if isinstance(shape, Polygon) for v in shape.vertices]
    if not local:
        return body.position, body.diameter
    xs, ys = [v[0] for v in local], [v[1] for v in local]
    mx, my = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    cos, sin = math.cos(body.angle), math.sin(body.angle)
    px, py = body.position
    return (px + cos * mx - sin * my, py + sin * mx + cos * my), max(max(xs) - min(xs), max(ys) - min(ys))


def _visible(body: Body, width: float, height: float) -> bool:
    """Some piece of the body overlaps the world rectangle [0, width] x [0, height] the picture shows.

    Convex pieces against the rectangle by separating axes (the rectangle's two and each edge
    normal of the polygon); a circle by its centre's distance to the rectangle.
    """
    px, py = body.position
    for shape, verts in zip(body.shapes, body.world_vertices(), strict=True):
        if isinstance(shape, Circle):
            dx = max(0.0 - px, 0.0, px - width)
            dy = max(0.0 - py, 0.0, py - height)
            if dx * dx + dy * dy <= shape.radius * shape.radius:
                return True
            continue
        xs, ys = [v[0] for v in verts], [v[1] for v in verts]
        if max(xs) < 0 or min(xs) > width or max(ys) < 0 or min(ys) > height:
            continue
        corners = ((0.0, 0.0), (width, 0.0), (width, height), (0.0, height))
        if all(_overlap_on_normal(verts, corners, k) for k in range(len(verts))):
            return True
    return False


def _overlap_on_normal(verts: list[tuple[float, float]], corners: tuple, k: int) -> bool:
    """The polygon and the rectangle overlap along the normal of the polygon's k-th edge."""
    (ax, ay), (bx, by) = verts[k], verts[(k + 1) % len(verts)]
    nx, ny = ay - by, bx - ax
    mine = [nx * x + ny * y for x, y in verts]
    theirs = [nx * x + ny * y for x, y in corners]
    return max(mine) >= min(theirs) and max(theirs) >= min(mine)


def direction(dx: float, dy: float) -> str | None:
    """Dominant axis of an image-frame motion (y down): LEFT/RIGHT/UP/DOWN; None at rest (`sim.claims`)."""
    return claims.dominant((dx, dy))


def rotation(spin: float) -> str | None:
    """CLOCKWISE / COUNTER-CLOCKWISE of a world angular velocity change (y-up world, CCW > 0)."""
    return claims.rotation(spin)


def _world_vector_to_image(frame: ImageFrame, vx: float, vy: float) -> tuple[float, float]:
    return frame.length_to_image(vx), -frame.length_to_image(vy)


def _event(subject: str, target: str, point: tuple[float, ...], static: bool, motion: tuple[float, float] | None,
           spin: float, index: int, step: int) -> Event:
    """An Event with the claims true of it (`sim.claims.templates`)."""
    turn = None if static else claims.rotation(spin)
    dirs = claims.directions(motion)
    return Event(
        subject=subject, target=target, point=point, direction=claims.dominant(motion), rotation=turn,
        target_index=index, step=step, static=static,
        motion=None if motion is None else _round(motion),  # type: ignore[arg-type]
        templates=claims.templates(subject, target, static, dirs, turn), directions=dirs,
    )


def collision_event(scene: Scene, hit: Collision) -> Event:
    """The ACTION event: what the action object first hits, where, and how the target moves.

    A static target does not move: no motion, direction or rotation (the engine's velocity change
    for it is the action object's own rebound, which describes the ball, not the target).
    """
    frame = frame_of(scene)
    body = scene.bodies[hit.body]
    motion = None if not body.dynamic else _world_vector_to_image(frame, *hit.velocity_change)
    return _event(claims.ACTION, body.name, _round(frame.to_image(*hit.point)), not body.dynamic, motion,
                  hit.spin_change, hit.body, hit.step)


def chain_event(scene: Scene, motion: Motion) -> Event:
    """The CHAIN event: where the goal object first changes its motion, and how it then moves."""
    frame = frame_of(scene)
    body = scene.bodies[scene.goal.body1]
    velocity = _world_vector_to_image(frame, *motion.velocity)
    return _event(claims.CHAIN, body.name, _round(frame.to_image(*motion.position)), not body.dynamic, velocity,
                  motion.spin, scene.goal.body1, motion.step)


def placements(objects: tuple[SceneObject, ...], action: Action) -> tuple[Placement, ...]:
    """Where the action object's centre sits relative to every object and to the whole scene."""
    rel = tuple(
        Placement(reference=o.name, label=relative_label(action.x, action.y, o.bbox), index=o.index)
        for o in objects
    )
    return (*rel, Placement(reference=WHOLE_SCENE, label=scene_label(action.x, action.y)))


def build_outcome(
    scene: Scene,
    action: Action | None,
    trace: Trace | None,
    invalid_reason: str | None = None,
) -> Outcome:
    """Assemble an Outcome. `trace` None with a reason: INVALID; both None: nothing ran."""
    objects = scene_objects(scene)
    if trace is None:
        status = SimulationStatus.INVALID if invalid_reason else None
        return Outcome(
            env=scene.env, task_id=scene.task_id, objects=objects, action=action, status=status,
            invalid_reason=invalid_reason, placements=placements(objects, action) if action else (),
        )
    events = []
    if trace.first_collision is not None:
        events.append(collision_event(scene, trace.first_collision))
    if trace.chain is not None:
        events.append(chain_event(scene, trace.chain))
    first = trace.first_contact[0] if trace.first_contact else None
    return Outcome(
        env=scene.env,
        task_id=scene.task_id,
        objects=objects,
        action=action,
        status=SimulationStatus.SOLVED if trace.solved else SimulationStatus.NOT_SOLVED,
        steps=trace.steps,
        events=tuple(events),
        placements=placements(objects, action) if action else (),
        first_contact_index=first,
    )
