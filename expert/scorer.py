"""The expert the service calls: `load(split)` -> `Expert`, whose `p_success` scores actions of a task.

`p_success(task_id, actions, action_space, block)` is the one interface the service uses (the Monte-Carlo
expert, `expert.mc.MonteCarloExpert`, has the same): actions in either PHYRE action space, validity
decided here once, and each p a function of (task, action) alone, never of what it was batched with
(`expert.fast` scores in padded passes).
"""

from __future__ import annotations

from collections import OrderedDict
from functools import cache
from pathlib import Path

import numpy as np
import torch

from expert.fast import in_passes, pixel_logits
from expert.model import ExpertNet, SceneFeatures, load_checkpoint, observation
from expert.validity import valid_mask
from sim.errors import BadActionError
from sim.phyre.actions import pixel_to_normalized
from sim.phyre.tasks import load_scene

WEIGHTS_DIR = Path(__file__).parent / "weights"
SPLITS = ("full", "cross1", "cross2", "cross3")  # the shipped checkpoints (paper: full and three splits)
FEATURE_CACHE_SIZE = 512  # encoded scenes kept per Expert (LRU); ~100 KB each
ENVS = ("phyre",)  # the environments the shipped experts are trained on
# `normalized`: PHYRE's [0, 1]^3; `pixel`: the prompt's [x, y, r] in image pixels (y down, r in 2..32).
ACTION_SPACES = ("normalized", "pixel")


def normalized_actions(actions: np.ndarray, action_space: str = "normalized") -> np.ndarray:
    """N x 3 actions of either action space as PHYRE-normalised actions (float64).

    Raises:
        sim.errors.BadActionError: an unknown action space, or rows that are not [x, y, r].
    """
    if action_space not in ACTION_SPACES:
        raise BadActionError(
            f"unknown action_space {action_space!r}; known: {', '.join(ACTION_SPACES)}", field="action_space"
        )
    arr = np.asarray(actions, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise BadActionError("actions: each must be [x, y, r]", field="actions")
    return arr if action_space == "normalized" else pixel_to_normalized(arr)


class Expert:
    """p(success | task, action) from one checkpoint; encodes each task's scene once (LRU-cached)."""

    def __init__(self, model: ExpertNet, logit_offset: float, split: str, device: str = "cpu") -> None:
        self.model = model.eval()
        self.logit_offset = logit_offset
        self.split = split
        self.device = device
        self._features: OrderedDict[str, SceneFeatures] = OrderedDict()

    @torch.no_grad()
    def features(self, task_id: str) -> SceneFeatures:
        """The encoded scene of a task (computed once, then served from the LRU cache)."""
        if task_id in self._features:
            self._features.move_to_end(task_id)
            return self._features[task_id]
        obs = torch.from_numpy(observation(load_scene(task_id)))[None].to(self.device)
        feats = self.model.encode(obs)
        self._features[task_id] = feats
        if len(self._features) > FEATURE_CACHE_SIZE:
            self._features.popitem(last=False)
        return feats

    @torch.inference_mode()
    def p_success(
        self, task_id: str, actions: np.ndarray, action_space: str = "normalized", block: int | None = None
    ) -> np.ndarray:
        """Success probabilities (N, float64) of N x 3 actions; INVALID actions get 0.0.

        INVALID = out of range, ball outside the scene, or ball occluding a body (the simulator's
        rules, `expert.validity`). Each p is bitwise the same however the actions are grouped or
        ordered (`expert.fast.in_passes`); `block` is accepted for callers written when that needed
        fixed-size batches, and changes nothing. Unknown task ids raise `sim.errors.UnknownTaskError`;
        an unknown action space `sim.errors.BadActionError`.
        """
        actions = normalized_actions(actions, action_space)
        out = np.zeros(len(actions), dtype=np.float64)
        valid = valid_mask(load_scene(task_id), np.nan_to_num(actions, nan=-1.0))
        if not valid.any():
            return out
        feats = self.features(task_id)
        chosen = torch.from_numpy(actions[valid]).float().to(self.device)
        offset = self.logit_offset
        p = in_passes(chosen, lambda part: torch.sigmoid(pixel_logits(self.model, feats, part) + offset))
        out[valid] = p.double().cpu().numpy()
        return out


def weights_path(split: str) -> Path:
    """Path of a shipped checkpoint; unknown splits raise ValueError naming the known ones."""
    if split not in SPLITS:
        raise ValueError(f"unknown expert split {split!r}; known: {', '.join(SPLITS)}")
    return WEIGHTS_DIR / f"{split}.pt"


@cache
def load(split: str = "full", device: str = "cpu") -> Expert:
    """The shipped expert of a split (full, cross1, cross2, cross3), loaded once per process."""
    return load_path(weights_path(split), split, device)


def load_path(path: Path, split: str = "custom", device: str = "cpu") -> Expert:
    """An expert from any checkpoint file (not cached); stacked checkpoints give a `StackedExpert`."""
    from expert import stacked

    raw = torch.load(path, map_location=device, weights_only=True)
    if raw.get("kind") == stacked.KIND:
        return stacked.load(raw, split, device)
    model, data = load_checkpoint(path, device)
    return Expert(model, float(data["logit_offset"]), split, device)
