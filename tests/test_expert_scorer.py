"""The shipped experts: they load, score known solving actions above known failures on held-out tasks,
give the same output twice, encode a scene once for 10,000 actions, and zero INVALID actions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import expert
from expert.weights import SPLITS, load_path, weights_path
from sim.phyre.tasks import PAPER_TEST_TEMPLATES, split_task_ids

DEV = json.loads((Path(__file__).parent / "data/expert_dev_actions.json").read_text())["tasks"]
SEED = 0
MIN_PAIRWISE_WIN = 0.6  # share of (solving, failing) pairs of a held-out task ranked the right way


def _auc(expert_: expert.Expert, tasks: list[dict]) -> float:
    wins = []
    for task in tasks:
        p_solved = expert_.p_success(task["task_id"], np.array(task["solved"]))
        p_failed = expert_.p_success(task["task_id"], np.array(task["failed"]))
        wins += [float(s > f) + 0.5 * float(s == f) for s in p_solved for f in p_failed]
    return float(np.mean(wins))


@pytest.mark.parametrize("split", SPLITS)
def test_shipped_weights_load_and_have_a_card(split: str) -> None:
    path = weights_path(split)
    assert path.exists() and path.with_suffix(".md").exists()
    assert path.stat().st_size < 5_000_000
    model = expert.load(split)
    assert model is expert.load(split)  # cached per process
    assert model.split == split


@pytest.mark.parametrize("split", ["cross1", "cross2", "cross3"])
def test_known_solutions_beat_known_failures_on_held_out_tasks(split: str) -> None:
    held_out = [t for t in DEV if t["task_id"][:5] in PAPER_TEST_TEMPLATES[split]]
    assert held_out and all(t["task_id"] in split_task_ids(f"{split}-test") for t in held_out)
    assert _auc(expert.load(split), held_out) >= MIN_PAIRWISE_WIN


def test_full_model_ranks_known_solutions_first() -> None:
    assert _auc(expert.load("full"), DEV) >= MIN_PAIRWISE_WIN


def test_same_input_same_output() -> None:
    task_id = DEV[0]["task_id"]
    actions = np.random.default_rng(SEED).uniform(size=(500, 3))
    first = expert.load("full").p_success(task_id, actions)
    fresh = load_path(weights_path("full")).p_success(task_id, actions)
    assert np.array_equal(first, fresh)
    assert np.array_equal(first, expert.load("full").p_success(task_id, actions))


def test_invalid_actions_score_zero_and_probabilities_are_in_range() -> None:
    task_id = DEV[1]["task_id"]
    actions = np.vstack([np.random.default_rng(SEED).uniform(size=(200, 3)),
                         [[1.5, 0.5, 0.5], [0.0, 0.5, 1.0], [-0.1, 0.2, 0.2]]])
    p = expert.load("cross2").p_success(task_id, actions)
    assert p.shape == (203,) and p.dtype == np.float64
    assert np.all((p >= 0) & (p <= 1)) and np.all(p[-3:] == 0.0)


def test_ten_thousand_actions_in_one_call_encode_the_scene_once() -> None:
    # Speed is measured by benchmarks/expert_speed.py (a ratio in one run), not asserted here.
    scorer = load_path(weights_path("full"))
    actions = np.random.default_rng(SEED).uniform(size=(10_000, 3))
    task_id = DEV[2]["task_id"]
    p = scorer.p_success(task_id, actions)
    assert p.shape == (10_000,) and list(scorer._features) == [task_id]
    cached = scorer._features[task_id]
    assert np.array_equal(p, scorer.p_success(task_id, actions))
    assert scorer._features[task_id] is cached  # the second call reuses the encoding
