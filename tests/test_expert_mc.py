"""The MC expert: seeded, 0.0 for INVALID actions, 1/K resolution."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from expert import mc_p_success
from expert.mc import jittered

DEV = json.loads((Path(__file__).parent / "data/expert_dev_actions.json").read_text())["tasks"]
K = 8


def test_same_seed_same_p() -> None:
    task = DEV[0]
    action = task["solved"][0]
    first = mc_p_success(task["task_id"], action, k=K, seed=5)
    assert first == mc_p_success(task["task_id"], action, k=K, seed=5)
    assert 0.0 <= first <= 1.0 and (first * K).is_integer()
    assert np.array_equal(jittered(action, K, 5), jittered(action, K, 5))
    assert not np.array_equal(jittered(action, K, 5), jittered(action, K, 6))


def test_invalid_action_scores_zero() -> None:
    task_id = DEV[0]["task_id"]
    assert mc_p_success(task_id, [1.5, 0.5, 0.5]) == 0.0  # out of range
    assert mc_p_success(task_id, [0.0, 0.5, 1.0]) == 0.0  # ball outside the scene
