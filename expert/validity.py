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


def _segment_distance(px: np.ndarray, py: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> np.ndarray:
    dx, dy = b[0] - a[0], b[1] - a[1]
    length2 = dx * dx + dy * dy
    if length2 == 0:
        t = np.zeros_like(px)
    else:
        t = np.clip(((px - a[0]) * dx + (py - a[1]) * dy) / length2, 0.0, 1.0)
    return np.hypot(px - (a[0] + t * dx), py - (a[1] + t * dy))


def occluded_mask(scene: Scene, balls: np.ndarray) -> np.ndarray:
    """True where a ball occludes some scene body, walls included (`sim.phyre.actions.occluded_body`)."""
    x = balls[:, 0].astype(np.float64)
    y = balls[:, 1].astype(np.float64)
    r = balls[:, 2].astype(np.float64)
    hit = np.zeros(len(balls), dtype=bool)
    for body in scene.bodies:
        px, py = body.position
        for shape, verts in zip(body.shapes, body.world_vertices(), strict=True):
            if isinstance(shape, Circle):
                hit |= np.hypot(x - px, y - py) + OCCLUSION_EPS < r + shape.radius
                continue
            n = len(verts)
            inside = np.ones(len(balls), dtype=bool)
            distance = np.full(len(balls), np.inf)
            for i in range(n):
                (ax, ay), (bx, by) = verts[i], verts[(i + 1) % n]
                inside &= (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= 0
                distance = np.minimum(distance, _segment_distance(x, y, (ax, ay), (bx, by)))
            hit |= inside | (distance + OCCLUSION_EPS < r)
    return hit


def valid_mask(scene: Scene, actions: np.ndarray) -> np.ndarray:
    """True where the action is simulated (in range, inside the scene, occluding nothing)."""
    balls, ok = quantised_balls(actions)
    ok = ok.copy()
    if ok.any():
        ok[ok] = ~occluded_mask(scene, balls[ok])
    return ok
