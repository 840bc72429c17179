"""Which of many PHYRE-normalised actions are valid in a scene: `sim.phyre.actions`' rules, vectorised.

`sim.phyre.actions.map_normalized` and `occluded_body` decide one action at a time in Python
(~0.1 ms each); scoring 10,000 actions needs the same rules over arrays. The rules and constants
are theirs (imported, not restated); `tests/test_expert_validity.py` checks the two agree.
"""

from __future__ import annotations

import numpy as np

from sim.phyre.actions import MAX_RADIUS, MIN_RADIUS, OCCLUSION_EPS, POSITION_SCALE
from sim.scene import Circle, Scene

SCENE_SIZE = 256  # PHYRE scenes are 256 x 256 px (`src/if/scene.thrift`)


def quantised_balls(actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Balls (N x 3 int: x, y, r in world pixels) and the in-range-and-in-scene mask of N actions.

    PHYRE's ball mapper: scale, check the floats, then truncate x, y and round r half to even
    (`phyre/action_mappers.py:132-156, 213-221, 281-289`).
    """
    a = np.asarray(actions, dtype=np.float64).reshape(-1, 3)
    in_range = np.all((a >= 0.0) & (a <= 1.0), axis=1)
    x_f, y_f = a[:, 0] * POSITION_SCALE, a[:, 1] * POSITION_SCALE
    r_f = MIN_RADIUS + a[:, 2] * (MAX_RADIUS - MIN_RADIUS)
    in_scene = (r_f <= x_f) & (x_f <= SCENE_SIZE - r_f) & (r_f <= y_f) & (y_f <= SCENE_SIZE - r_f)
    balls = np.stack([np.trunc(x_f), np.trunc(y_f), np.round(r_f)], axis=1)
    balls = np.where(np.isfinite(balls), balls, 0).astype(np.int64)
    return balls, in_range & in_scene


def _polygon_hit(x: np.ndarray, y: np.ndarray, r: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where a ball lies inside a polygon (edges a -> b) or closer than its radius to an edge.

    `sim.phyre.actions.occluded_body`'s arithmetic, for all edges at once (balls x edges).
    """
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    x, y = x[:, None], y[:, None]
    inside = np.all((bx - ax) * (y - ay) - (by - ay) * (x - ax) >= 0, axis=1)
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = np.divide((x - ax) * dx + (y - ay) * dy, length2, out=np.zeros((len(x), len(ax))), where=length2 != 0)
    t = np.clip(t, 0.0, 1.0)
    distance = np.hypot(x - (ax + t * dx), y - (ay + t * dy)).min(axis=1)
    return inside | (distance + OCCLUSION_EPS < r)


class _Balls:
    """Balls sorted by centre x, to find by bisection the few that can reach a shape's bounding box."""

    def __init__(self, x: np.ndarray, y: np.ndarray, r: np.ndarray) -> None:
        self.order = np.argsort(x, kind="stable")
        self.x_sorted = x[self.order]
        self.x, self.y, self.r = x, y, r

    def near(self, x0: float, y0: float, x1: float, y1: float, extra: float = 0.0) -> np.ndarray:
        """Indices of the balls that come within 1 px (+ `extra`) of the box (x0, y0, x1, y1)."""
        reach = MAX_RADIUS + 1 + extra
        lo, hi = np.searchsorted(self.x_sorted, [x0 - reach, x1 + reach])
        rows = self.order[lo:hi + np.searchsorted(self.x_sorted[hi:], x1 + reach, side="right")]
        x, y, reach = self.x[rows], self.y[rows], self.r[rows] + 1 + extra
        return rows[(x + reach >= x0) & (x - reach <= x1) & (y + reach >= y0) & (y - reach <= y1)]


def occluded_mask(scene: Scene, balls: np.ndarray) -> np.ndarray:
    """True where a ball occludes some scene body, walls included (`sim.phyre.actions.occluded_body`).

    Each shape is tested, with the simulator's arithmetic, only against the balls that come within
    1 px of its bounding box: any other ball is farther than its radius from the shape and not
    inside it. A flat polygon (no area) is tested against every ball.
    """
    x = balls[:, 0].astype(np.float64)
    y = balls[:, 1].astype(np.float64)
    r = balls[:, 2].astype(np.float64)
    hit = np.zeros(len(balls), dtype=bool)
    index = _Balls(x, y, r)
    for body in scene.bodies:
        px, py = body.position
        for shape, verts in zip(body.shapes, body.world_vertices(), strict=True):
            if isinstance(shape, Circle):
                near = index.near(px, py, px, py, shape.radius)
                hit[near] |= np.hypot(x[near] - px, y[near] - py) + OCCLUSION_EPS < r[near] + shape.radius
                continue
            a = np.asarray(verts, dtype=np.float64)
            b = np.concatenate([a[1:], a[:1]])
            flat = np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]) == 0
            near = np.arange(len(balls)) if flat else index.near(*a.min(axis=0), *a.max(axis=0))
            hit[near] |= _polygon_hit(x[near], y[near], r[near], a, b)
    return hit


def valid_mask(scene: Scene, actions: np.ndarray) -> np.ndarray:
    """True where the action is simulated (in range, inside the scene, occluding nothing)."""
    balls, ok = quantised_balls(actions)
    ok = ok.copy()
    if ok.any():
        ok[ok] = ~occluded_mask(scene, balls[ok])
    return ok
