"""PHYRE ball-tier action mapping: normalised or pixel actions to a quantised ball, and INVALID rules."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.errors import BadActionError
from sim.scene import Circle, Scene

MIN_RADIUS = 2  # `phyre/action_mappers.py:147`
MAX_RADIUS = 256 // 8  # `phyre/action_mappers.py:148`
POSITION_SCALE = 255  # x_f = a0 * 255 (`phyre/action_mappers.py:141-156`)
OCCLUSION_EPS = 1e-5  # `src/simulator/geometry.h:20`
ACTION_SPACES = ("normalized", "pixel")

OUT_OF_RANGE = "out_of_range"  # a component outside [0, 1] (`action_mappers.py:213-215`)
OUTSIDE_SCENE = "outside_scene"  # ball not inside the 256x256 scene (`action_mappers.py:132-136`)
OCCLUDES_BODY = "occludes_scene_body"  # overlaps a body, walls included (`action_simulator.py:169-174`)


@dataclass(frozen=True, slots=True)
class Ball:
    """The quantised user ball in PHYRE world pixels (y up)."""

    x: int
    y: int
    r: int


@dataclass(frozen=True, slots=True)
class MappedAction:
    """A mapped action: the ball, or why it is INVALID (then `ball` may still say where it was)."""

    ball: Ball | None
    invalid_reason: str | None = None


def _numbers(action: Sequence[float]) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in action)
    except (TypeError, ValueError):
        raise BadActionError(f"action must be 3 numbers [x, y, r], got {action!r:.80}") from None
    if len(values) != 3:
        raise BadActionError(f"action must be 3 numbers [x, y, r], got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise BadActionError("action values must be finite numbers")
    return values  # type: ignore[return-value]


def _in_scene(x: float, y: float, r: float) -> bool:
    return r <= x <= 256 - r and r <= y <= 256 - r


def map_normalized(action: Sequence[float]) -> MappedAction:
    """PHYRE's ball mapper: [x, y, r] in [0, 1]^3 -> ball; checks done on floats before quantising."""
    a0, a1, a2 = _numbers(action)
    if not all(0.0 <= a <= 1.0 for a in (a0, a1, a2)):
        return MappedAction(None, OUT_OF_RANGE)
    x_f, y_f, r_f = a0 * POSITION_SCALE, a1 * POSITION_SCALE, MIN_RADIUS + a2 * (MAX_RADIUS - MIN_RADIUS)
    ball = Ball(int(x_f), int(y_f), round(r_f))  # truncate x, y; round half to even r (`:281-289`)
    if not _in_scene(x_f, y_f, r_f):
        return MappedAction(ball, OUTSIDE_SCENE)
    return MappedAction(ball)


def map_pixel(action: Sequence[float]) -> MappedAction:
    """The prompt's pixel action: x, y in 0..255 on the image (y = 0 at the top), r in 2..32.

    The image point goes through the one image<->world conversion (PHYRE: world y = 256 - image y);
    the centre is truncated and r rounded like PHYRE's quantisation, then PHYRE's scene check applies.
    """
    x, y, r = _numbers(action)
    if not (0 <= x <= 255 and 0 <= y <= 255 and MIN_RADIUS <= r <= MAX_RADIUS):
        return MappedAction(None, OUT_OF_RANGE)
    from sim.coords import ImageFrame

    wx, wy = ImageFrame(256, 256).to_world(x, y)
    ball = Ball(int(wx), int(wy), round(r))
    if not _in_scene(ball.x, ball.y, ball.r):
        return MappedAction(ball, OUTSIDE_SCENE)
    return MappedAction(ball)


def map_action(action: Sequence[float], action_space: str) -> MappedAction:
    """Map an action of either space; unknown spaces raise BadActionError naming `action_space`."""
    if action_space == "normalized":
        return map_normalized(action)
    if action_space == "pixel":
        return map_pixel(action)
    raise BadActionError(
        f"unknown action_space {action_space!r}; known: {', '.join(ACTION_SPACES)}", field="action_space"
    )


def pixel_to_normalized(actions: np.ndarray) -> np.ndarray:
    """Pixel actions (N x 3) as normalised actions that PHYRE's mapper turns into the same balls.

    `map_pixel` quantises to the ball (int(x), int(256 - y), round(r)); this picks, per component,
    a value a in [0, 1] with a * 255 (or 2 + a * 30) equal to that ball's value exactly in float64,
    so what the expert reads is what the simulator runs, edge placements included.
    """
    from sim.coords import ImageFrame

    arr = np.asarray(actions, dtype=np.float64).reshape(-1, 3)
    wx, wy = ImageFrame(256, 256).to_world(arr[:, 0], arr[:, 1])
    x = _exact_preimage(np.floor(wx), float(POSITION_SCALE), 0.0)
    y = _exact_preimage(np.floor(wy), float(POSITION_SCALE), 0.0)
    r = _exact_preimage(np.round(arr[:, 2]), float(MAX_RADIUS - MIN_RADIUS), float(MIN_RADIUS))
    return np.stack([x, y, r], axis=1)


def normalized_actions(actions: np.ndarray, action_space: str = "normalized") -> np.ndarray:
    """N x 3 actions of either action space as PHYRE-normalised actions (float64).

    Raises:
        sim.errors.BadActionError: an unknown action space, or rows that are not [x, y, r].
    """
    if action_space not in ACTION_SPACES:
        raise BadActionError(
            f"unknown action_space {action_space!r}; known: {', '.join(ACTION_SPACES)}", field="action_space"
        )
    arr = np.asarray(actions, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise BadActionError("actions: each must be [x, y, r]", field="actions")
    return arr if action_space == "normalized" else pixel_to_normalized(arr)


def _exact_preimage(target: np.ndarray, scale: float, offset: float) -> np.ndarray:
    # a with offset + a * scale == target exactly (searched among the quotient's float neighbours).
    base = (target - offset) / scale
    out = base.copy()
    found = offset + base * scale == target
    down = up = base
    for _ in range(4):
        down, up = np.nextafter(down, -np.inf), np.nextafter(up, np.inf)
        for candidate in (up, down):
            hit = ~found & (offset + candidate * scale == target)
            out[hit] = candidate[hit]
            found |= hit
    return out


def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / length2))
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


def _inside(px: float, py: float, vertices: tuple[tuple[float, float], ...]) -> bool:
    # Convex, counter-clockwise vertices: inside when left of (or on) every edge.
    n = len(vertices)
    for i in range(n):
        ax, ay = vertices[i]
        bx, by = vertices[(i + 1) % n]
        if (bx - ax) * (py - ay) - (by - ay) * (px - ax) < 0:
            return False
    return True


_GEOMETRY: dict[tuple[str, str], tuple] = {}


def _geometry(scene: Scene) -> tuple[tuple[int, float, float, float, tuple, tuple], ...]:
    # Per body shape: (index, x, y, circle radius or -1, world polygon vertices, their bounding box),
    # once per scene, keyed by its id (hashing a whole Scene costs more than the check).
    key = (scene.env, scene.task_id)
    if key not in _GEOMETRY:
        _GEOMETRY[key] = _shape_geometry(scene)
    return _GEOMETRY[key]


def _shape_geometry(scene: Scene) -> tuple[tuple[int, float, float, float, tuple, tuple], ...]:
    out = []
    for body in scene.bodies:
        px, py = body.position
        for shape, verts in zip(body.shapes, body.world_vertices(), strict=True):
            radius = shape.radius if isinstance(shape, Circle) else -1.0
            box = (min(v[0] for v in verts), min(v[1] for v in verts), max(v[0] for v in verts),
                   max(v[1] for v in verts)) if verts else (0.0, 0.0, 0.0, 0.0)
            out.append((body.index, px, py, radius, tuple(verts), box))
    return tuple(out)


def occluded_body(scene: Scene, ball: Ball) -> int | None:
    """Index of the first body the ball occludes (walls included), or None.

    Polygon: centre inside, or distance to it + 1e-5 < r. Circle: centre distance + 1e-5 < r + R.
    Exact touching is allowed (`src/simulator/image_to_box2d.cpp:210-228`, `geometry.h:146-163`).
    """
    bx, by, r = ball.x, ball.y, ball.r
    for index, px, py, radius, verts, (x0, y0, x1, y1) in _geometry(scene):
        if radius >= 0:
            if math.hypot(bx - px, by - py) + OCCLUSION_EPS < r + radius:
                return index
            continue
        if bx + r <= x0 or bx - r >= x1 or by + r <= y0 or by - r >= y1:
            continue  # at least r away from the polygon's bounding box: neither inside nor closer than r
        if _inside(bx, by, verts):
            return index
        n = len(verts)
        if min(_segment_distance(bx, by, *verts[i], *verts[(i + 1) % n]) for i in range(n)) + OCCLUSION_EPS < r:
            return index
    return None
