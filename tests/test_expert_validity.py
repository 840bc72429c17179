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
