"""Trace -> Outcome: objects, the action object's first collision, the chain event, placements.

Shared by every environment; all geometry goes through the scene's ImageFrame.
"""

from __future__ import annotations

from sim.coords import ImageFrame
from sim.engine import Collision, Motion, Trace
from sim.labels import WHOLE_SCENE, relative_label, scene_label
from sim.outcome import Action, Event, Outcome, Placement, SceneObject, SimulationStatus
from sim.scene import Scene

# Below this change of angular velocity (rad/s) a touched body "does not turn": rotation None.
ROTATION_THRESHOLD = 0.1
# Image coordinates are rounded to this many decimals (1e-4 px): far below any reward's
# resolution, and it keeps float noise (217.60000000000002) out of the JSON.
DECIMALS = 4
# Below this change of speed (image px/s) the push has no direction of its own; the action
# object's incoming direction is used instead.
PUSH_THRESHOLD = 1e-3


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
    frame = frame_of(scene)
    out = []
    for body in scene.objects():
        x, y = _round(frame.to_image(*body.position))
        bbox = _round(frame.bbox_to_image(body.bbox()))
        out.append(
            SceneObject(
                name=body.name, x=x, y=y, size=round(frame.length_to_image(body.diameter), DECIMALS), bbox=bbox,
                label=scene_label(x, y), index=body.index,
            )
        )
    return tuple(out)


def direction(dx: float, dy: float) -> str:
    """Dominant axis of an image-frame vector (y down): LEFT/RIGHT/UP/DOWN."""
    if abs(dx) >= abs(dy):
        return "RIGHT" if dx >= 0 else "LEFT"
    return "DOWN" if dy > 0 else "UP"


def rotation(spin: float) -> str | None:
    """CLOCKWISE / COUNTER-CLOCKWISE of a world angular velocity change (y-up world, CCW > 0)."""
    if abs(spin) < ROTATION_THRESHOLD:
        return None
    return "COUNTER-CLOCKWISE" if spin > 0 else "CLOCKWISE"


def _world_vector_to_image(frame: ImageFrame, vx: float, vy: float) -> tuple[float, float]:
    return frame.length_to_image(vx), -frame.length_to_image(vy)


def collision_event(scene: Scene, hit: Collision) -> Event:
    """The ACTION event: what the action object first hits, where, and which way it is pushed."""
    frame = frame_of(scene)
    dx, dy = _world_vector_to_image(frame, *hit.velocity_change)
    if dx * dx + dy * dy < PUSH_THRESHOLD:
        dx, dy = _world_vector_to_image(frame, *hit.incoming)
    return Event(
        subject="ACTION",
        target=scene.bodies[hit.body].name,
        point=_round(frame.to_image(*hit.point)),
        direction=direction(dx, dy),
        rotation=rotation(hit.spin_change),
        target_index=hit.body,
        step=hit.step,
    )


def chain_event(scene: Scene, motion: Motion) -> Event:
    """The CHAIN event: where and which way the goal object first moves."""
    frame = frame_of(scene)
    dx, dy = _world_vector_to_image(frame, *motion.velocity)
    return Event(
        subject="CHAIN",
        target=scene.bodies[scene.goal.body1].name,
        point=_round(frame.to_image(*motion.position)),
        direction=direction(dx, dy),
        rotation=rotation(motion.spin),
        target_index=scene.goal.body1,
        step=motion.step,
    )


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
