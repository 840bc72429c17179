"""The hybrid expert: (prior * learned p + solving copies) / (prior + K); INVALID 0; deterministic."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import shipped_split

import expert
from expert import HybridExpert, MonteCarloExpert
from expert.cache import SOLVED, status_of
from expert.mc import jittered
from expert.validity import valid_mask
from sim.phyre.actions import pixel_to_normalized
from sim.phyre.tasks import load_scene

DEV = json.loads((Path(__file__).parent / "data/expert_dev_actions.json").read_text())["tasks"]
K, PRIOR, SIGMA, SEED = 4, 2.0, 0.02, 0


@pytest.fixture(scope="module")
def learned() -> expert.Expert:
    return expert.load(shipped_split())


def _actions(task: dict) -> np.ndarray:
    """A task's solving and failing dev actions, solving first."""
    return np.asarray(task["solved"][:3] + task["failed"][:3], dtype=np.float64)


def _solving_copies(task_id: str, action: np.ndarray, k: int) -> int:
    """The MC expert's rule restated: its jittered copies, each valid one simulated on its own."""
    copies = jittered(action, k, SEED, SIGMA)
    ok = valid_mask(load_scene(task_id), copies)
    return sum(bool(v) and status_of(task_id, c) == SOLVED for c, v in zip(copies, ok, strict=True))


def test_p_is_the_beta_posterior_mean_of_the_learned_p_and_the_mc_copies(learned: expert.Expert) -> None:
    hybrid = HybridExpert(learned, k=K, sigma=SIGMA, prior=PRIOR, seed=SEED)
    counts = []
    for task in DEV[:4]:
        actions = _actions(task)
        p_learned = learned.p_success(task["task_id"], actions)
        solved = np.asarray([_solving_copies(task["task_id"], a, K) for a in actions])
        counts += solved.tolist()
        expected = (PRIOR * p_learned + solved) / (PRIOR + K)
        got = hybrid.p_success(task["task_id"], actions)
        assert np.allclose(got, expected, rtol=0, atol=1e-12)
    assert 0 < sum(counts) and len(set(counts)) > 1  # the rollouts moved p, and not all alike


def test_its_limits_are_the_mc_and_the_learned_experts(learned: expert.Expert) -> None:
    task = DEV[1]
    actions = _actions(task)
    mc = MonteCarloExpert(k=K, sigma=SIGMA, seed=SEED).p_success(task["task_id"], actions)
    assert np.allclose(HybridExpert(learned, k=K, prior=0.0).p_success(task["task_id"], actions), mc)
    only_learned = HybridExpert(learned, k=0, prior=PRIOR).p_success(task["task_id"], actions)
    assert np.allclose(only_learned, learned.p_success(task["task_id"], actions))


def test_invalid_actions_score_zero_without_rollouts(learned: expert.Expert) -> None:
    task_id = DEV[0]["task_id"]
    invalid = np.asarray([[1.5, 0.5, 0.5], [0.0, 0.5, 1.0], [0.5, -0.1, 0.2]])  # out of range / outside
    valid = np.asarray(DEV[0]["solved"][:1], dtype=np.float64)
    p = HybridExpert(learned, k=K).p_success(task_id, np.concatenate([invalid, valid]))
    assert p[:3].tolist() == [0.0, 0.0, 0.0] and p[3] > 0.0


def test_deterministic_and_independent_of_batching(learned: expert.Expert) -> None:
    task = DEV[2]
    actions = _actions(task)
    together = HybridExpert(learned, k=K).p_success(task["task_id"], actions)
    again = HybridExpert(learned, k=K).p_success(task["task_id"], actions[::-1])[::-1]
    one_by_one = np.concatenate([
        HybridExpert(learned, k=K).p_success(task["task_id"], a[None]) for a in actions
    ])
    assert np.array_equal(together, again) and np.array_equal(together, one_by_one)


def test_pixel_actions_score_as_their_normalised_actions(learned: expert.Expert) -> None:
    task_id = DEV[3]["task_id"]
    pixel = np.asarray([[128, 30, 10], [60, 200, 20], [200, 100, 5]], dtype=np.float64)
    hybrid = HybridExpert(learned, k=K)
    by_pixel = hybrid.p_success(task_id, pixel, "pixel")
    assert np.array_equal(by_pixel, hybrid.p_success(task_id, pixel_to_normalized(pixel)))


@pytest.mark.parametrize(
    ("k", "prior"), [(-1, 2.0), (4, -0.5), (0, 0.0), (4, float("nan")), (4, float("inf"))]
)
def test_bad_parameters_are_refused(learned: expert.Expert, k: int, prior: float) -> None:
    with pytest.raises(ValueError, match="hybrid expert"):
        HybridExpert(learned, k=k, prior=prior)
