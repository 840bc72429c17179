"""`expert.validity` agrees with the simulator's one-action rules (`sim.phyre.actions`)."""

from __future__ import annotations

import numpy as np
import pytest

from expert.validity import valid_mask
from sim.phyre.actions import map_normalized, occluded_body
from sim.phyre.tasks import all_task_ids, load_scene

SEED = 3


@pytest.mark.parametrize("task_id", all_task_ids()[::500])
def test_valid_mask_matches_map_and_occlusion(task_id: str) -> None:
    scene = load_scene(task_id)
    actions = np.random.default_rng(SEED).uniform(-0.05, 1.05, size=(200, 3))
    expected = []
    for a in actions:
        mapped = map_normalized(a)
        expected.append(mapped.invalid_reason is None and occluded_body(scene, mapped.ball) is None)
    assert valid_mask(scene, actions).tolist() == expected


def test_edges_of_the_scene() -> None:
    scene = load_scene(all_task_ids()[0])
    actions = np.array([[0.0, 0.5, 0.0], [1.0, 0.5, 0.0], [0.5, 0.5, 1.0], [1.01, 0.5, 0.1]])
    expected = [map_normalized(a).invalid_reason is None
                and occluded_body(scene, map_normalized(a).ball) is None for a in actions]
    assert valid_mask(scene, actions).tolist() == expected


@pytest.mark.parametrize("task_id", ["00000:000", "00010:025", "00013:011", "00020:000"])
def test_balls_touching_bodies_match_the_one_action_rule(task_id: str) -> None:
    # Integer-pixel balls around every body's bounding box, radii 2..32: the cases where the vectorised
    # test only looks at nearby balls and where the ball's surface is within a pixel of a body's.
    scene = load_scene(task_id)
    rng = np.random.default_rng(SEED)
    balls = []
    for body in scene.bodies:
        x0, y0, x1, y1 = body.bbox()
        xs = rng.integers(int(x0) - 34, int(x1) + 35, size=150)
        ys = rng.integers(int(y0) - 34, int(y1) + 35, size=150)
        balls.append(np.column_stack([xs, ys, rng.integers(2, 33, size=150)]))
    ball = np.clip(np.concatenate(balls), [0, 0, 2], [255, 255, 32])
    actions = np.column_stack([(ball[:, 0] + 0.5) / 255, (ball[:, 1] + 0.5) / 255, (ball[:, 2] - 2) / 30])
    expected = []
    for a in actions:
        mapped = map_normalized(a)
        expected.append(mapped.invalid_reason is None and occluded_body(scene, mapped.ball) is None)
    assert 0 < sum(expected) < len(expected)
    assert valid_mask(scene, actions).tolist() == expected
