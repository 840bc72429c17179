"""The held-out sets of every kind: fixed, apart from the training data, and shaped as documented."""

from __future__ import annotations

import numpy as np

from expert import heldout, near
from expert.cache import action_set
from expert.validity import valid_mask
from sim.phyre.tasks import load_scene

TASK = "00012:034"


def test_near_and_policy_actions_surround_the_solving_actions() -> None:
    centres = np.array([[0.3, 0.6, 0.4], [0.7, 0.5, 0.2]])
    actions, kinds = heldout.around("in-sample", TASK, centres)
    again, _ = heldout.around("in-sample", TASK, centres)
    assert np.array_equal(actions, again)  # fixed
    assert len(actions) == len(heldout.NEAR_SIGMAS) * heldout.NEAR_PER_SIGMA + heldout.POLICY_PER_TASK
    dist = np.abs(actions[:, None] - centres[None]).max(-1).min(1)  # to the closest centre, max over axes
    for sigma in heldout.NEAR_SIGMAS:
        d = dist[kinds == f"near-{sigma}"]
        assert d.max() < 6 * sigma and np.median(d) > 0.5 * sigma  # spread at its own scale
    policy = dist[kinds == "policy"]
    half = heldout.POLICY_PER_TASK // 2
    assert (policy[:half] < 6 * heldout.POLICY_SIGMA).all()
    assert valid_mask(load_scene(TASK), actions[kinds == "policy"][half:]).all()  # the uniform half is valid
    assert np.median(policy[half:]) > 0.1  # ... and not near the centres


def test_search_actions_are_fresh_and_fixed() -> None:
    a = heldout.search_actions("in-sample", TASK)
    assert a.shape == (heldout.SEARCH, 3) and np.array_equal(a, heldout.search_actions("in-sample", TASK))
    assert not np.isin(a[:, 0], action_set()[:, 0]).any()  # not the training cache's actions
    assert not np.isin(a[:, 0], heldout.task_actions("in-sample", TASK)[:, 0]).any()


def test_no_task_without_a_solution_gets_near_actions() -> None:
    actions, kinds = heldout.around("in-sample", TASK, np.zeros((0, 3)))
    assert actions.shape == (0, 3) and kinds.shape == (0,)


def test_training_perturbations_use_their_own_seeds() -> None:
    centres = np.array([[0.3, 0.6, 0.4]])
    train, _, _ = near.perturb(centres, 40, (near.NEAR_SEED, 0, 3))
    held, _ = heldout.around("in-sample", TASK, centres)
    assert not np.isin(train[:, 0], held[:, 0]).any()


def test_the_quality_table_leaves_invalid_actions_out() -> None:
    from benchmarks.expert_quality import table

    kinds = np.array(["uniform"] * 4 + ["near-0.03"] * 4)
    solved = np.array([1, 0, 0, 0, 1, 1, 0, 0], bool)
    valid = np.array([1, 1, 1, 0, 1, 1, 1, 0], bool)  # the INVALID ones score high and never solve
    p = np.array([0.9, 0.1, 0.2, 0.99, 0.6, 0.3, 0.4, 0.99])
    data = heldout.HeldOut("t", tuple(["a"] * 4 + ["b"] * 4), kinds, np.zeros((8, 3)), valid, solved)
    t = table(p, data)
    assert t["uniform"] == 1.0  # 0.9 above 0.1 and 0.2; the INVALID 0.99 would have made no difference here
    assert t["near-0.03"] == 0.5  # 0.6 > 0.4 but 0.3 < 0.4; with the INVALID 0.99 counted it would be 0.25
    assert t["per_task"] == 0.75 and "policy" not in t
