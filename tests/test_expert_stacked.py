"""The stacked expert: object features, the object network, its checkpoint and training, targeted draws."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from expert import heldout, near, stacked, targeted
from expert.cache import NOT_SOLVED, SOLVED, action_set
from expert.model import ExpertNet, ModelConfig, save_checkpoint
from expert.objects import FAR, SceneArrays, relations, scene_arrays
from expert.objnet import NEAREST, ObjectConfig, ObjectNet, select
from expert.stacked_train import StackedConfig, train_stacked
from expert.validity import valid_mask
from expert.weights import load_path
from sim.phyre.tasks import all_task_ids, load_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from expert_quality import ece, roc_auc  # noqa: E402

TASK = "00000:000"


def _one(task_id: str) -> SceneArrays:
    return SceneArrays.stack([scene_arrays(load_scene(task_id))]).index(torch.tensor([0]))


def test_relations_see_the_body_under_the_ball() -> None:
    scene = load_scene(TASK)
    arrays = _one(TASK)
    goal = scene.bodies[scene.goal.body1]
    x0, _, x1, y1 = goal.bbox()
    # A small ball right above the middle of goal body 1, 20 px over its top.
    a = torch.tensor([[[(x0 + x1) / 2 / 255, (y1 + 20 + 2) / 255, 0.0]]])
    rel = relations(arrays, a)[0, 0]
    slot = int(arrays.goal[0, 0])
    assert rel[slot, 8] == 1.0  # first hit
    assert rel[slot, 3] > 0  # horizontal overlap
    assert abs(float(rel[slot, 4]) * 256 - 20) < 1.5  # height of the ball's bottom over the top
    assert abs(float(rel[slot, 2]) * 256 - 20) < 1.5  # surface gap (a ball under a ball: same 20 px)


def test_select_puts_goal_bodies_first_and_pads_to_a_fixed_size() -> None:
    scene = load_scene(TASK)
    arrays = _one(TASK)
    actions = torch.tensor(action_set()[:50], dtype=torch.float32)[None]
    order, rel, mask = select(arrays, actions)
    assert order.shape == (1, 50, NEAREST) and rel.shape[:3] == (1, 50, NEAREST)
    slots = [b.index for b in scene.objects()]
    assert slots[int(order[0, 0, 0])] == scene.goal.body1 and slots[int(order[0, 0, 1])] == scene.goal.body2
    assert mask[0, :, :len(slots)].all() and not mask[0, :, len(slots):].any()


def test_mirrored_arrays_mirror_the_relations() -> None:
    arrays = _one("00008:029")
    a = torch.tensor([[[0.3, 0.8, 0.2]]])
    m = a.clone()
    m[..., 0] = 1 - a[..., 0] + 1 / 255
    left, right = relations(arrays, a)[0, 0], relations(arrays.mirrored(), m)[0, 0]
    assert torch.allclose(left[:, 0], -right[:, 0], atol=2e-3)  # dx flips
    assert torch.allclose(left[:, 1:4], right[:, 1:4], atol=2e-3)  # dy, surface gap, overlap stay
    assert torch.allclose(left[:, 6], right[:, 7], atol=2e-3)  # distance to the left edge <-> right edge


def _tiny_checkpoint(path: Path, task_ids: tuple[str, ...]) -> None:
    torch.manual_seed(0)
    base = ExpertNet(ModelConfig(width=4, hidden=8))
    net = ObjectNet(ObjectConfig(hidden=8, head=8, embed=4, n_tasks=len(task_ids)))
    stacked.save(path, base.eval(), -3.0, net.eval(), stacked.Vocabulary(task_ids), {"test": True})


def test_stacked_checkpoint_loads_through_the_scorer(tmp_path: Path) -> None:
    path = tmp_path / "s.pt"
    _tiny_checkpoint(path, (TASK,))
    e = load_path(path, "full")
    assert isinstance(e, stacked.StackedExpert) and e.split == "full"
    actions = np.vstack([np.random.default_rng(0).uniform(size=(300, 3)), [[1.5, 0.5, 0.5], [np.nan, 0.5, 0.5]]])
    p = e.p_success(TASK, actions)
    assert p.shape == (302,) and p.dtype == np.float64 and np.all((p >= 0) & (p <= 1))
    valid = valid_mask(load_scene(TASK), np.nan_to_num(actions, nan=-1.0))
    assert np.all(p[~valid] == 0.0) and np.all(p[valid] > 0)
    assert np.array_equal(p, load_path(path).p_success(TASK, actions))  # deterministic
    # Scored in chunks or at once: the same numbers.
    assert np.allclose(p[:100], e.p_success(TASK, actions[:100]), atol=1e-6)
    # An unknown task is scored too (its "unknown" embedding).
    assert e.vocab.task("00001:000") == 0 and e.p_success("00001:000", actions[:5]).shape == (5,)


def _fake_cache(folder: Path) -> None:
    folder.mkdir()
    rng = np.random.default_rng(0)
    block = np.where(rng.uniform(size=(25, 128)) < 0.1, SOLVED, NOT_SOLVED).astype(np.int8)
    np.save(folder / "a000-t000.npy", block)
    np.savez(folder / "x00-t000.npz", rows=np.arange(25, dtype=np.int32), cols=np.full(25, 5000, np.int32),
             statuses=np.full(25, SOLVED, np.int8), q=np.full(25, 0.01))


def test_training_writes_a_checkpoint_that_scores(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    _fake_cache(cache)
    base = tmp_path / "base.pt"
    save_checkpoint(base, ExpertNet(ModelConfig(width=4, hidden=8)), step=0, seed=0, logit_offset=-2.0, meta={})
    out = tmp_path / "full.pt"
    meta = train_stacked(StackedConfig(split="full", base=str(base), steps=3, batch=64, warmup=1), out, cache,
                         progress=False)
    assert meta["data"]["pairs"] == 25 * 128 + 25 and meta["data"]["train_tasks"] == 25
    e = load_path(out)
    assert e.vocab.task(all_task_ids()[3]) == 4 and e.vocab.task(all_task_ids()[30]) == 0
    assert e.p_success(all_task_ids()[3], action_set()[:7]).shape == (7,)
    again = tmp_path / "again.pt"
    train_stacked(StackedConfig(split="full", base=str(base), steps=3, batch=64, warmup=1), again, cache,
                  progress=False)
    np.testing.assert_array_equal(  # same data, same seed: the same expert, bit for bit
        load_path(again).p_success(all_task_ids()[3], action_set()[:50]),
        e.p_success(all_task_ids()[3], action_set()[:50]),
    )


def test_targeted_draws_are_distinct_and_follow_the_proposal() -> None:
    q = np.array([0.7, 0.1, 0.1, 0.05, 0.05])
    picks = [targeted.draw(np.arange(5), q, 2, seed) for seed in range(400)]
    assert all(len(set(p)) == 2 for p in picks)
    assert np.array_equal(picks[0], targeted.draw(np.arange(5), q, 2, 0))
    share = np.mean([0 in p for p in picks])
    assert share > 0.8  # the heavy column is almost always drawn


def test_held_out_actions_are_valid_fixed_and_apart_from_the_cache() -> None:
    a = heldout.task_actions("in-sample", TASK, 50)
    assert a.shape == (50, 3) and valid_mask(load_scene(TASK), a).all()
    assert np.array_equal(a, heldout.task_actions("in-sample", TASK, 50))
    assert not np.isin(a[:, 0], action_set()[:, 0]).any()
    assert len(heldout.set_tasks("in-sample")) == 125 and len(heldout.set_tasks("unseen")) == 125


def test_roc_auc_matches_pairwise_counting() -> None:
    rng = np.random.default_rng(0)
    s, y = rng.integers(0, 5, 200).astype(float), rng.uniform(size=200) < 0.3
    pairs = [(a > b) + 0.5 * (a == b) for a in s[y] for b in s[~y]]
    assert math.isclose(roc_auc(s, y), float(np.mean(pairs)))
    assert roc_auc(np.arange(10.0), np.arange(10) >= 5) == 1.0


def test_ece_is_zero_when_calibrated_and_large_when_not() -> None:
    p = np.repeat([0.05, 0.55, 0.95], 100)
    assert ece(p, p)[0] == pytest.approx(0.0)
    assert ece(p, 1 - p)[0] > 0.4
    assert json.dumps(ece(p, p)[1])  # bins are plain numbers


def test_every_ball_over_a_body_has_a_first_hit() -> None:
    # "No such gap" must lose to every real gap: a ball anywhere over some body (the highest balls
    # included, gaps near the scene's height) always marks one body as the first it would hit.
    tasks = all_task_ids()[::125]
    arrays = SceneArrays.stack([scene_arrays(load_scene(t)) for t in tasks])
    grid = torch.tensor([[x, y, 0.0] for x in np.linspace(0.02, 0.98, 9) for y in (0.5, 0.9, 1.0)])
    rel = relations(arrays, grid.expand(len(tasks), -1, -1))
    candidate, first = rel[..., 9] > 0, rel[..., 8] > 0
    has_candidate = candidate.any(-1)
    assert has_candidate.sum() > len(tasks)  # the grid does reach over bodies
    assert torch.equal(first.any(-1), has_candidate)
    assert not (first & ~candidate).any()

def test_an_away_proposal_leaves_out_candidates_near_known_solutions(tmp_path: Path) -> None:
    _tiny_checkpoint(tmp_path / "net.pt", (TASK,))
    expert = load_path(tmp_path / "net.pt")
    known = np.array([[0.5, 0.5, 0.5]])
    cols, q = targeted.proposal(expert, TASK, 2048, known, away=0.2)
    dist = np.sqrt(((action_set()[cols] - known) ** 2).sum(-1))
    all_cols, all_q = targeted.proposal(expert, TASK, 2048)
    assert (dist > 0.2).all() and set(cols) < set(all_cols)  # the ball of radius 0.2 holds ~3% of the cube
    kept = np.isin(all_cols, cols)
    assert np.isclose(q.sum(), 1.0) and np.allclose(q, all_q[kept] / all_q[kept].sum())  # q ∝ p on the rest


def test_balanced_centres_give_each_solving_region_the_same_share() -> None:
    # Nine solving actions crowd one region, one stands alone far away: each region should get half the draws.
    rng = np.random.default_rng(5)
    centres = np.concatenate([0.2 + rng.normal(scale=0.01, size=(9, 3)), [[0.8, 0.8, 0.8]]])
    w = near.region_weights(centres)
    assert np.isclose(w[:9].sum(), 0.5) and np.isclose(w[9], 0.5)
    _, _, chosen = near.perturb(centres, 4000, (1, 2, 3), balanced=True)
    alone = (chosen == centres[9]).all(1).mean()
    assert 0.45 < alone < 0.55  # 4,000 draws: a standard error of 0.008
