"""CRAFT scene states as the project's Scene: bodies, names and poses for pictures and r_G.

CRAFT's camera (Testbed/Framework/Camera.hpp/.cpp at hucvl/craft 85c50b2: centre (0, 20), half
extents 25 x 25 on a square frame) shows the world x in [-25, 25], y in [-5, 45]. The Scene's world
is that square moved to the origin (x + 25, y + 5), 50 x 50 units, so `sim.coords.ImageFrame` maps it
onto the 256x256 image as it does for every environment (5.12 px a unit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from functools import cache
from typing import Any

from sim.engine import Frame
from sim.scene import Body, Circle, Color, Goal, Polygon, Scene, ShapeType
from sim.craft.simulate import SHAPE_CODES, SIZE_CODES, CraftSceneError

WORLD_SIZE = 50.0
SHIFT = (25.0, 5.0)  # CRAFT world point + SHIFT = Scene world point
BASKET_WALL = 0.3  # drawn thickness of the basket's chain (a line in Box2D)

COLORS = {
    "gray": Color.GRAY, "red": Color.RED, "blue": Color.BLUE, "green": Color.GREEN, "brown": Color.BROWN,
    "purple": Color.PURPLE, "cyan": Color.CYAN, "yellow": Color.YELLOW, "black": Color.BLACK,
}
KINDS = {
    "cube": ShapeType.CUBE, "triangle": ShapeType.TRIANGLE, "circle": ShapeType.CIRCLE,
    "static_ball": ShapeType.CIRCLE, "platform": ShapeType.PLATFORM, "ramp": ShapeType.RAMP,
    "basket": ShapeType.BASKET, "table": ShapeType.PLATFORM, "ground": ShapeType.GROUND,
    "wall_l": ShapeType.UNDEFINED, "wall_r": ShapeType.UNDEFINED,
}
_RADII = {("circle", "small"): 1.0, ("circle", "large"): 2.0, ("static_ball", "small"): 3.0, ("static_ball", "large"): 3.0}


@cache
def _outline(shape: str, size: str) -> tuple[tuple[float, float], ...]:
    """The shape's vertices in its body frame, as the native core builds them."""
    from craft_native import vertices

    flat = vertices(SHAPE_CODES[shape], SIZE_CODES[size])
    return tuple((flat[i], flat[i + 1]) for i in range(0, len(flat), 2))


def _basket_walls(chain: Sequence[tuple[float, float]]) -> tuple[Polygon, ...]:
    """The basket's open chain as thin convex quads, one per segment (the Scene holds convex pieces)."""
    out = []
    for (x0, y0), (x1, y1) in zip(chain, chain[1:]):
        dx, dy = x1 - x0, y1 - y0
        length = (dx * dx + dy * dy) ** 0.5
        nx, ny = -dy / length * BASKET_WALL / 2, dx / length * BASKET_WALL / 2
        out.append(Polygon(((x0 - nx, y0 - ny), (x1 - nx, y1 - ny), (x1 + nx, y1 + ny), (x0 + nx, y0 + ny))))
    return tuple(out)


def _shapes(shape: str, size: str) -> tuple[Circle | Polygon, ...]:
    if (shape, size) in _RADII:
        return (Circle(_RADII[(shape, size)]),)  # a 128-gon in Box2D; drawn as its circumcircle
    outline = _outline(shape, size)
    return _basket_walls(outline) if shape == "basket" else (Polygon(outline),)


def _body(index: int, obj: Mapping[str, Any], pose: tuple[float, float, float] | None = None) -> Body:
    shape, size = obj.get("shape"), obj.get("size")
    if shape not in KINDS or size not in SIZE_CODES:
        raise CraftSceneError(f"objects[{index}]: unknown shape or size", field=f"objects[{index}]")
    x, y, angle = pose if pose is not None else (*obj["2dCoords"], obj["angle"])
    shapes = _shapes(shape, size)
    if obj.get("bodyType") == 0 and isinstance(shapes[0], Polygon):
        # A static body never moves: hold it at its outline's centre, unrotated, so that its position
        # says where it is (the walls' and the ground's boxes sit far from their body origin).
        c, s = math.cos(angle), math.sin(angle)
        world = [tuple((x + c * px - s * py, y + s * px + c * py) for px, py in p.vertices) for p in shapes]
        points = [v for poly in world for v in poly]
        x = sum(p[0] for p in points) / len(points)
        y = sum(p[1] for p in points) / len(points)
        shapes = tuple(Polygon(tuple((px - x, py - y) for px, py in poly)) for poly in world)
        angle = 0.0
    body = Body(
        index=index, color=COLORS.get(obj.get("color"), Color.BLACK), shape_type=KINDS[shape],
        dynamic=obj.get("bodyType") != 0, shapes=shapes, position=(x + SHIFT[0], y + SHIFT[1]), angle=angle,
        diameter=0.0, is_wall=shape in ("wall_l", "wall_r"),
    )
    x0, y0, x1, y1 = body.bbox()
    return replace(body, diameter=max(x1 - x0, y1 - y0))


def scene_from_state(scene_state: Mapping[str, Any], task_id: str = "") -> Scene:
    """A Scene from a CRAFT scene state (a scene spec, or either entry of `scene_states`).

    Body i is `objects[i]`; `extra["unique_ids"][i]` its CRAFT uniqueID.
    """
    objects = scene_state.get("objects") if isinstance(scene_state, Mapping) else None
    if not isinstance(objects, list) or not objects:
        raise CraftSceneError("scene must have a non-empty 'objects' list", field="scene_spec.objects")
    bodies = tuple(_body(i, obj) for i, obj in enumerate(objects))
    return Scene(
        env="craft", task_id=task_id, width=WORLD_SIZE, height=WORLD_SIZE, bodies=bodies,
        goal=Goal(-1, -1, relation="NONE"), description="CRAFT scene",
        extra={"unique_ids": [obj.get("uniqueID") for obj in objects]},
    )


def frame_of_poses(scene: Scene, step: int, poses: Sequence[tuple[float, float, float]]) -> Frame:
    """A recorded CRAFT pose list (CRAFT world, scene order) as a Frame of the Scene's world; static
    bodies keep the Scene's own pose (see `_body`)."""
    return Frame(step=step, poses=tuple(
        (x + SHIFT[0], y + SHIFT[1], a) if body.dynamic else (*body.position, body.angle)
        for body, (x, y, a) in zip(scene.bodies, poses, strict=True)
    ))
