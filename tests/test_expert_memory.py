"""The memory of training rollouts: a Beta-posterior refinement of p that is sharp where the data is dense."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from benchmarks.expert_quality import roc_auc
from expert import memory
from expert.weights import load_path
from expert.stacked import with_memory
from tests.test_expert_stacked import TASK, _tiny_checkpoint


def _memory(actions: np.ndarray, solved: np.ndarray, task: str = TASK, h: float = 0.01, prior: float = 2.0,
            r_scale: float = 1.0) -> memory.Memory:
    return memory.Memory.isotropic((task,), np.array([0, len(actions)]), actions, solved, h, prior, r_scale)


def test_one_remembered_rollout_at_the_action_counts_as_one_observation() -> None:
    m = _memory(np.array([[0.5, 0.5, 0.5]]), np.array([1.0]), prior=2.0)
    p = torch.tensor([0.1, 0.1])
    q = m.refine(TASK, torch.tensor([[0.5, 0.5, 0.5], [0.9, 0.9, 0.9]]), p)
    assert math.isclose(float(q[0]), (2 * 0.1 + 1) / (2 + 1), rel_tol=1e-6)  # Beta posterior after 1 success
    assert float(q[1]) == float(p[1])  # far beyond the cutoff: unchanged
    assert torch.equal(m.refine("00001:000", torch.tensor([[0.5, 0.5, 0.5]]), p[:1]), p[:1])  # no memory


def test_the_weight_falls_off_as_a_gaussian_of_the_distance() -> None:
    m = _memory(np.array([[0.5, 0.5, 0.5]]), np.array([0.0]), h=0.01, prior=1.0)
    q = float(m.refine(TASK, torch.tensor([[0.51, 0.5, 0.5]]), torch.tensor([1.0]))[0])
    w = math.exp(-0.5)  # one bandwidth away
    assert math.isclose(q, 1.0 / (1.0 + w), rel_tol=1e-5)


def test_state_round_trip_keeps_actions_to_the_quantum() -> None:
    rng = np.random.default_rng(0)
    a = rng.uniform(size=(50, 3))
    m = _memory(a, rng.uniform(size=50) < 0.5)
    back = memory.Memory.from_state(m.to_state())
    assert np.abs(back.actions - a).max() <= 1 / memory.QUANT
    assert np.array_equal(back.solved, m.solved) and np.allclose(back.bandwidths, m.bandwidths)
    assert np.allclose(back.priors, m.priors)


def test_the_fit_finds_a_sharp_boundary_the_network_misses() -> None:
    # A solving region whose edge is at x = 0.5 (y, r irrelevant), sampled densely; the "network" says 0.3
    # everywhere. Fitted by leave-one-out, the memory should rank fresh points across the edge well.
    rng = np.random.default_rng(1)
    train = np.clip(0.5 + rng.normal(scale=0.03, size=(400, 3)), 0, 1)
    y = (train[:, 0] < 0.5).astype(np.float32)
    m, report = memory.build((TASK,), [(train, y)], [np.full(400, 0.3)])
    assert report["loo_logloss_fitted"] < report["net_logloss"]
    h = m.block(TASK)[2]
    assert h[0] < 0.03 and h[0] < h[1] and h[0] < h[2]  # narrow across the edge (x), wide along it
    test = np.clip(0.5 + rng.normal(scale=0.03, size=(300, 3)), 0, 1).astype(np.float32)
    q = m.refine(TASK, torch.from_numpy(test), torch.full((300,), 0.3)).numpy()
    assert roc_auc(q, test[:, 0] < 0.5) > 0.9


def test_select_keeps_near_rollouts_and_others_close_to_a_solution() -> None:
    actions = np.array([[0.5, 0.5, 0.5], [0.55, 0.5, 0.5], [0.95, 0.95, 0.95], [0.9, 0.9, 0.9], [0.52, 0.5, 0.5]])
    statuses = np.array([1, -1, -1, -1, 0])
    near = np.array([False, False, False, True, True])
    assert memory.select(actions, statuses, near).tolist() == [True, True, False, True, False]  # INVALID dropped


def test_a_stacked_checkpoint_with_memory_scores_each_action_alone(tmp_path: Path) -> None:
    path = tmp_path / "net.pt"
    _tiny_checkpoint(path, (TASK,))
    plain = load_path(path)
    rng = np.random.default_rng(2)
    actions = rng.uniform(size=(400, 3))
    p0 = plain.p_success(TASK, actions)
    valid = p0 > 0
    centre = actions[np.flatnonzero(valid)[0]]
    m = _memory(np.array([centre]), np.array([1.0]), h=0.01, prior=2.0)
    with_memory(path, tmp_path / "mem.pt", m, {"note": "test"})
    e = load_path(tmp_path / "mem.pt")
    p = e.p_success(TASK, actions)
    assert np.array_equal(p[~valid], p0[~valid])  # INVALID stays 0
    far = np.linalg.norm(actions - centre, axis=1) > memory.CUTOFF * 0.01 * 1.01
    assert np.allclose(p[far], p0[far], atol=1e-7) and p[np.flatnonzero(valid)[0]] > p0[np.flatnonzero(valid)[0]]
    alone = np.array([e.p_success(TASK, actions[i:i + 1])[0] for i in range(0, 400, 37)])
    assert np.array_equal(alone, p[::37])  # the same bits alone as in a batch


def test_the_cell_index_skips_only_queries_whose_weights_are_all_zero() -> None:
    # Brute force (every query against every rollout) and the indexed lookup must give the same p.
    rng = np.random.default_rng(3)
    mem = np.clip(0.4 + rng.normal(scale=0.02, size=(300, 3)), 0, 1)
    y = (mem[:, 0] + mem[:, 2] < 0.8).astype(np.float32)
    m = _memory(mem, y, h=0.004, prior=0.5, r_scale=2.0)
    queries = np.concatenate([rng.uniform(size=(500, 3)), np.clip(0.4 + rng.normal(scale=0.03, size=(500, 3)), 0, 1)])
    q = torch.from_numpy(queries.astype(np.float32))
    p = torch.full((1000,), 0.2)
    h = torch.tensor([0.004, 0.004, 0.002])  # r weighted twice: half the bandwidth
    brute = torch.from_numpy(memory.posterior(q.numpy(), p.numpy(), m.actions, m.solved, h.numpy(), 0.5))
    fast = m.refine(TASK, q, p)
    assert torch.allclose(fast, brute, atol=1e-6)
    assert int((fast != p).sum()) > 100  # the near queries did meet the kernel


def test_each_task_gets_its_own_kernel_by_leave_one_out() -> None:
    # Task A: a sharp edge across x, densely sampled (narrow in x wins); task B: outcomes independent of
    # the action (coin flips at rate 0.5; only averaging over many neighbours helps: wide everywhere).
    rng = np.random.default_rng(4)
    a = np.clip(0.5 + rng.normal(scale=0.02, size=(400, 3)), 0, 1)
    b = np.clip(0.5 + rng.normal(scale=0.02, size=(400, 3)), 0, 1)
    ya, yb = (a[:, 0] < 0.5).astype(np.float32), (rng.uniform(size=400) < 0.5).astype(np.float32)
    m, report = memory.build(("A", "B"), [(a, ya), (b, yb)], [np.full(400, 0.3), np.full(400, 0.3)])
    assert m.block("A")[2][0] < m.block("B")[2][0]
    assert report["tasks_fitted"] == 2 and report["loo_logloss_fitted"] < report["net_logloss"]


def test_a_checkpoint_of_the_first_memory_form_still_loads() -> None:
    # First form: int16 = round(x * QUANT) - 2^15, one uint8 per outcome, one common bandwidth.
    a = np.array([[0.25, 0.5, 0.75], [0.1, 0.2, 0.3]])
    state = {"task_ids": [TASK], "starts": torch.tensor([0, 2]),
             "actions": torch.from_numpy((np.round(a * memory.QUANT) - 32_768).astype(np.int16)),
             "solved": torch.tensor([1, 0], dtype=torch.uint8), "bandwidth": 0.015, "prior": 0.5, "r_scale": 0.5}
    m = memory.Memory.from_state(state)
    assert np.abs(m.actions - a).max() <= 1 / memory.QUANT and m.solved.tolist() == [1.0, 0.0]
    assert np.allclose(m.block(TASK)[2], [0.015, 0.015, 0.03]) and m.block(TASK)[3] == 0.5  # r_scale 0.5: h / 0.5
