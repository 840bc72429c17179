"""Level file -> the shared Scene model, with the paper's colour remap and the physics to rebuild it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

from sim.scene import Body, Circle, Color, Goal, Polygon, Scene, ShapeType
from sim.vtools.geometry import (
    Poly,
    compound_frame,
    area_for_poly,
    centroid_for_poly,
    moment_for_circle,
    moment_for_poly,
    moment_for_segment,
    poly_validate,
    recenter,
    segs2poly,
)
from sim.vtools.levels import Level, level

WORLD_SIZE = 600.0  # every level's world.dims (tool-games environment/Trials/*/*.json)
RIGHT_ANGLE_TOL = 1e-6  # |cos| below this between edges counts as a right angle (BAR vs POLYGON)


@dataclass(frozen=True, slots=True)
class BodyPhysics:
    """What the engine needs beyond the Scene body, following main.js `PG*` constructors.

    `sensor` is a container's interior (local coordinates, Chipmunk winding), which takes part
    in placement checks and, for the goal container, in the goal rule.
    """

    name: str
    kind: str
    mass: float
    moment: float
    friction: float
    elasticity: float
    sensor: Poly | None = None


@dataclass(frozen=True, slots=True)
class GoalRule:
    """main.js `PGCond_*`: `kind` is "in" (SpecificInGoal), "many" (ManyInGoal) or "touch"
    (SpecificTouch); `region` the goal body index, `objects` the goal object indices."""

    kind: str
    region: int
    objects: tuple[int, ...]
    duration: float


def _num(value: object, default: float) -> float:
    return default if value is None else float(value)  # Falling_v2 has "1" and "3" as strings


def _is_bar(verts: Poly) -> bool:
    if len(verts) != 4:
        return False
    for i in range(4):
        a, b, c = verts[i - 1], verts[i], verts[(i + 1) % 4]
        u = (a[0] - b[0], a[1] - b[1])
        v = (c[0] - b[0], c[1] - b[1])
        cos = (u[0] * v[0] + u[1] * v[1]) / (math.hypot(*u) * math.hypot(*v))
        if abs(cos) > RIGHT_ANGLE_TOL:
            return False
    return True


def _polygon_kind(verts: tuple[tuple[float, float], ...]) -> ShapeType:
    # The Virtual Tools prompt's vocabulary: BAR, TRIANGLE, TRAPEZOID; anything else is a POLYGON.
    if _is_bar(verts):
        return ShapeType.BAR
    return {3: ShapeType.TRIANGLE, 4: ShapeType.TRAPEZOID}.get(len(verts), ShapeType.POLYGON)


def _local(polys: tuple[Poly, ...], origin: tuple[float, float]) -> tuple[Polygon, ...]:
    ox, oy = origin
    return tuple(Polygon(tuple((x - ox, y - oy) for x, y in p)) for p in polys)


def _size(shapes: tuple, position: tuple[float, float]) -> float:
    probe = Body(0, Color.BLACK, ShapeType.UNDEFINED, False, shapes, position, 0.0, 0.0)
    x0, y0, x1, y1 = probe.bbox()
    return max(x1 - x0, y1 - y0)


def _body(index: int, name: str, obj: dict, defaults: dict, color: Color) -> tuple[Body, BodyPhysics]:
    kind = obj["type"]
    density = _num(obj.get("density"), float(defaults["density"]))
    friction = _num(obj.get("friction"), float(defaults["friction"]))
    elasticity = _num(obj.get("elasticity"), float(defaults["elasticity"]))
    dynamic = density != 0 and kind != "Goal"
    wall = name.startswith("_")
    sensor_local: Poly | None = None
    if kind == "Ball":
        pos = (float(obj["position"][0]), float(obj["position"][1]))
        r = float(obj["radius"])
        shapes: tuple = (Circle(r),)
        mass = density * math.pi * r * r
        moment = moment_for_circle(mass, r)
        stype = ShapeType.BALL
    elif kind in ("Poly", "Goal"):
        verts = tuple((float(x), float(y)) for x, y in obj["vertices"])
        pos = centroid_for_poly(verts)
        shapes = _local((verts,), pos)
        local = recenter(verts)
        mass = 0.0 if kind == "Goal" else density * area_for_poly(local)
        moment = moment_for_poly(mass, local) if dynamic else 0.0
        stype = ShapeType.UNDEFINED if wall else _polygon_kind(verts)
    elif kind == "Container":
        pts = tuple((float(x), float(y)) for x, y in obj["points"])
        pos = centroid_for_poly(pts)
        r = float(obj["width"]) / 2
        local_pts = recenter(pts) if dynamic else pts
        area = math.pi * r * r
        moment = 0.0
        for a, b in zip(local_pts, local_pts[1:], strict=False):
            seg_area = 2 * r * math.dist(a, b)
            area += seg_area
            moment += moment_for_segment(seg_area * density, a, b)
        mass = density * area
        walls = segs2poly(local_pts, r)
        if dynamic:
            shapes = tuple(Polygon(p) for p in walls)
        else:
            shapes = _local(walls, pos)
        inner = local_pts if poly_validate(local_pts) else tuple(reversed(local_pts))
        sensor_local = inner if dynamic else tuple((x - pos[0], y - pos[1]) for x, y in inner)
        stype = ShapeType.JAR
    elif kind == "Compound":
        polys = tuple(tuple((float(x), float(y)) for x, y in p) for p in obj["polys"])
        if dynamic:
            pos, mass, moment = compound_frame(polys, density)
        else:
            areas = [area_for_poly(p) for p in polys]
            cents = [centroid_for_poly(p) for p in polys]
            total = sum(areas)
            pos = (sum(c[0] * a for c, a in zip(cents, areas, strict=True)) / total,
                   sum(c[1] * a for c, a in zip(cents, areas, strict=True)) / total)
            mass = moment = 0.0
        shapes = _local(polys, pos)
        stype = ShapeType.POLYGON
    else:  # Segment: supported by main.js but used by no shipped level
        raise ValueError(f"unsupported Virtual Tools object type {kind!r} ({name})")
    if not dynamic:
        mass = moment = 0.0
    body = Body(
        index=index, color=color, shape_type=stype, dynamic=dynamic, shapes=shapes, position=pos,
        angle=0.0, diameter=_size(shapes, pos), is_wall=wall, sensor=kind == "Goal",
    )
    return body, BodyPhysics(name, kind, mass, moment, friction, elasticity, sensor_local)


def _colour(name: str, obj: dict, goal_objects: set[str], region: str) -> Color:
    # Paper Appendix "Virtual Tool": goal object GREEN, goal area BLUE, static BLACK, dynamic GRAY.
    if name in goal_objects:
        return Color.GREEN
    if name == region:
        return Color.BLUE
    dynamic = float(obj.get("density", 1) or 0) != 0 and obj["type"] != "Goal"
    return Color.GRAY if dynamic else Color.BLACK


def _description(lv: Level, bodies: list[Body], rule: GoalRule) -> str:
    """The goal in the scene's own (remapped) colours, as the image and the prompt name the objects; the
    game's text, in the game's colours, after it ("Get the red ball into the green goal" is the GREEN BALL
    into the BLUE JAR here)."""
    movers = " and ".join(dict.fromkeys(f"the [{bodies[i].name}]" for i in rule.objects))
    verb = "to touch" if rule.kind == "touch" else "into"
    goal = f"Get {movers} {verb} the [{bodies[rule.region].name}]"
    return f"{goal}. (The game's own text, in its original colours: {lv.text!r}.)" if lv.text else f"{goal}."


def build_scene(lv: Level) -> Scene:
    """The initial Scene of a level: file objects in order (walls included), then block zones."""
    world = lv.world
    gcond = world["gcond"]
    goal_objects = list(gcond.get("objlist") or [gcond["obj"]])
    names = list(world["objects"])
    bodies: list[Body] = []
    physics: list[BodyPhysics] = []
    for i, name in enumerate(names):
        obj = world["objects"][name]
        colour = _colour(name, obj, set(goal_objects), gcond["goal"])
        body, phys = _body(i, name, obj, world["defaults"], colour)
        bodies.append(body)
        physics.append(phys)
    for name, blk in world.get("blocks", {}).items():
        verts = tuple((float(x), float(y)) for x, y in blk["vertices"])
        pos = centroid_for_poly(verts)
        shapes = _local((verts,), pos)
        bodies.append(Body(len(bodies), Color.DARK_GRAY, ShapeType.ZONE, False, shapes, pos, 0.0,
                           _size(shapes, pos), sensor=True))
        physics.append(BodyPhysics(name, "Block", 0.0, 0.0, 0.0, 0.0))
    kind = {"SpecificInGoal": "in", "ManyInGoal": "many", "SpecificTouch": "touch"}[gcond["type"]]
    rule = GoalRule(kind, names.index(gcond["goal"]), tuple(names.index(n) for n in goal_objects),
                    float(gcond["duration"]))
    return Scene(
        env="vtools", task_id=lv.name, width=WORLD_SIZE, height=WORLD_SIZE, bodies=tuple(bodies),
        goal=Goal(rule.objects[0], rule.region, "TOUCHING" if kind == "touch" else "IN"),
        description=_description(lv, bodies, rule),
        extra={"physics": tuple(physics), "rule": rule, "gravity": float(world["gravity"]),
               # js_contexts.py addTool gives the tool no material: main.js takes the world defaults
               "tool_material": (float(world["defaults"]["friction"]), float(world["defaults"]["elasticity"]))},
    )


@cache
def scene(task_id: str) -> Scene:
    """The initial Scene of a level id (built once per process)."""
    return build_scene(level(task_id))
