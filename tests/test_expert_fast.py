"""The scorers' fast path (`expert.fast`) gives the training-time forward passes' numbers, and each p
is a function of (task, action) alone: the same bits however the actions are batched or ordered."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import expert
from expert import fast
from expert.objects import relations
from expert.stacked import StackedExpert, base_logits
from expert.validity import valid_mask
from sim.phyre.tasks import all_task_ids, load_scene

SEED = 0
TASKS = all_task_ids()[3::250]  # one task of every 2-3 templates, 2 to 40 bodies
# Edges of the action space and of the scene, out of range and not numbers: INVALID ones must score 0.
EDGE_ACTIONS = np.array([[0, 0, 0], [1, 1, 1], [0, 1, 0], [1, 0, 1], [0.5, 0.5, 0], [0.5, 0.5, 1],
                         [0, 0.5, 0.5], [1, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 1, 0.5], [-1e-9, 0.5, 0.5],
                         [1 + 1e-9, 0.5, 0.5], [np.nan, 0.5, 0.5], [2 / 255, 0.5, 0], [253 / 255, 0.5, 0], [32 / 255, 32 / 255, 1]])


def _actions(n: int, seed: int = SEED) -> np.ndarray:
    return np.vstack([np.random.default_rng(seed).uniform(-0.02, 1.02, size=(n, 3)), EDGE_ACTIONS])


def _reference_p(model: expert.Expert | StackedExpert, task_id: str, actions: np.ndarray) -> np.ndarray:
    """p as the scorers computed it before `expert.fast`: the training-time forward, valid actions at once."""
    out = np.zeros(len(actions))
    valid = valid_mask(load_scene(task_id), np.nan_to_num(actions, nan=-1.0))
    chosen = torch.from_numpy(actions[valid]).float()
    with torch.no_grad():
        if isinstance(model, StackedExpert):
            enc, objects = model.features(task_id)
            z = base_logits(model.base, model.base_offset, enc, chosen)
            ids = torch.tensor([model.vocab.template(task_id)]), torch.tensor([model.vocab.task(task_id)])
            logits = model.net(objects.arrays, *ids, chosen[None], z[None])[0]
            logits = z + model.blend * (logits - z)  # the checkpoint's blend weight (1: the stacked model)
        else:
            logits = model.model.score(model.features(task_id), chosen[None])[0] + model.logit_offset
    out[valid] = torch.sigmoid(logits).double().numpy()
    return out


@pytest.mark.parametrize("split", ["full", "cross1"])
def test_fast_path_gives_the_forward_pass_probabilities(split: str) -> None:
    model = expert.load(split)
    worst = 0.0
    for task_id in TASKS:
        actions = _actions(700)
        p = model.p_success(task_id, actions)
        reference = _reference_p(model, task_id, actions)
        assert np.array_equal(p == 0, reference == 0)  # the same INVALID actions
        worst = max(worst, float(np.abs(p - reference).max()))
    assert worst <= 1e-6  # float rounding (measured ~1e-7: sums over bodies skip zero padding)


def test_pixel_logits_and_relations_are_bitwise_the_training_ones() -> None:
    # For one full pass (a multiple of ROWS) the rearranged computations round exactly as the originals.
    stacked = expert.load("full")
    actions = torch.from_numpy(np.random.default_rng(SEED).uniform(size=(2 * fast.ROWS, 3))).float()
    with torch.no_grad():
        for task_id in TASKS:
            enc, objects = stacked.features(task_id)
            pixel = stacked.base.score(enc, actions[None])[0]
            assert torch.equal(fast.pixel_logits(stacked.base, enc, actions), pixel)
            assert torch.equal(fast.scene_relations(objects.arrays, objects.shapes, actions),
                               relations(objects.arrays, actions[None])[0])


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(split=st.sampled_from(["full", "cross1"]), task=st.sampled_from(TASKS), seed=st.integers(0, 2**32 - 1),
       cuts=st.lists(st.integers(1, 400), min_size=1, max_size=4))
def test_p_is_the_same_whatever_the_batch(split: str, task: str, seed: int, cuts: list[int]) -> None:
    model = expert.load(split)
    actions = _actions(400, seed)
    alone = model.p_success(task, actions)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(actions))
    shuffled = np.empty(len(actions))
    for part in np.split(order, np.unique(np.clip(cuts, 1, len(actions) - 1))):
        shuffled[part] = model.p_success(task, actions[part])
    assert np.array_equal(shuffled, alone)
    one = int(rng.integers(len(actions)))
    assert model.p_success(task, actions[one:one + 1])[0] == alone[one]
