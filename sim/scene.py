"""One scene model for every environment: bodies, shapes, poses, names, goal."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum


class Color(IntEnum):
    """Body colours, with PHYRE's numbering (`src/if/shared.thrift` Color)."""

    WHITE = 0
    RED = 1
    GREEN = 2
    BLUE = 3
    PURPLE = 4
    GRAY = 5
    BLACK = 6
    LIGHT_RED = 7
    DARK_GRAY = 8  # not in PHYRE: Virtual Tools block zones
    # Not in PHYRE: CRAFT's other object colours.
    BROWN = 9
    CYAN = 10
    YELLOW = 11


class ShapeType(IntEnum):
    """Body shape kinds, with PHYRE's numbering (`src/if/scene.thrift` ShapeType)."""

    UNDEFINED = 0
    BALL = 1
    BAR = 2
    JAR = 3
    STANDINGSTICKS = 4
    # Not in PHYRE: Virtual Tools kinds.
    POLYGON = 10
    CONTAINER = 11
    GOAL = 12
    ZONE = 13
    TOOL = 14
    TRIANGLE = 15
    TRAPEZOID = 16
    # Not in PHYRE: CRAFT kinds (its triangles are TRIANGLE).
    CUBE = 17
    CIRCLE = 18
    PLATFORM = 19
    BASKET = 20
    RAMP = 21
    GROUND = 22


@dataclass(frozen=True, slots=True)
class Circle:
    """A circle centred on its body's position (world units)."""

    radius: float


@dataclass(frozen=True, slots=True)
class Polygon:
    """A convex polygon, vertices relative to the body's position, before its rotation."""

    vertices: tuple[tuple[float, float], ...]


Shape = Circle | Polygon


@dataclass(frozen=True, slots=True)
class Body:
    """A scene body. Coordinates are world units (PHYRE: pixels, y up).

    Attributes:
        index: position in the scene's body list (PHYRE's body index; walls are 0-3).
        color: colour, which also decides the VLM's name for it.
        shape_type: PHYRE's shape kind (BALL, BAR, JAR) or a Virtual Tools one.
        dynamic: True when it moves; static bodies never do.
        shapes: one or more convex pieces (a jar is three polygons).
        position: (x, y) of the body origin.
        angle: rotation in radians, counter-clockwise.
        diameter: PHYRE's `diameter` (the body's size).
        is_wall: a boundary body, left out of what a VLM is asked about.
        sensor: a region that other bodies pass through (Virtual Tools goals, block zones).
    """

    index: int
    color: Color
    shape_type: ShapeType
    dynamic: bool
    shapes: tuple[Shape, ...]
    position: tuple[float, float]
    angle: float
    diameter: float
    is_wall: bool = False
    sensor: bool = False

    @property
    def name(self) -> str:
        """The name a VLM uses for this body, e.g. `GREEN BALL`, `BLUE JAR`."""
        color = self.color.name.replace("_", " ")  # DARK_GRAY -> "DARK GRAY" (block zones)
        kind = {ShapeType.UNDEFINED: "WALL", ShapeType.CONTAINER: "CONTAINER"}.get(
            self.shape_type, self.shape_type.name
        )
        return f"{color} {kind}"

    def world_vertices(self) -> list[list[tuple[float, float]]]:
        """Each polygon's vertices in world coordinates (circles give an empty list entry)."""
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        px, py = self.position
        out = []
        for shape in self.shapes:
            if isinstance(shape, Circle):
                out.append([])
            else:
                out.append([(px + cos * x - sin * y, py + sin * x + cos * y) for x, y in shape.vertices])
        return out

    def bbox(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (x0, y0, x1, y1) in world coordinates."""
        xs: list[float] = []
        ys: list[float] = []
        px, py = self.position
        for shape, verts in zip(self.shapes, self.world_vertices(), strict=True):
            if isinstance(shape, Circle):
                xs += [px - shape.radius, px + shape.radius]
                ys += [py - shape.radius, py + shape.radius]
            else:
                xs += [v[0] for v in verts]
                ys += [v[1] for v in verts]
        return min(xs), min(ys), max(xs), max(ys)


@dataclass(frozen=True, slots=True)
class Goal:
    """The success relation: `body1` must touch `body2` (PHYRE) or be in a region (Virtual Tools)."""

    body1: int
    body2: int
    relation: str = "TOUCHING"


@dataclass(frozen=True, slots=True)
class Scene:
    """An initial scene: what an environment builds from a task id.

    `width`/`height` are the world's size in world units (PHYRE: 256, Virtual Tools: 600).
    `extra` carries environment data the shared model has no field for (kept opaque here).
    """

    env: str
    task_id: str
    width: float
    height: float
    bodies: tuple[Body, ...]
    goal: Goal
    description: str = ""
    extra: dict = field(default_factory=dict, compare=False, hash=False)

    def objects(self) -> tuple[Body, ...]:
        """The bodies a VLM is asked about: all but the walls."""
        return tuple(b for b in self.bodies if not b.is_wall)
