"""The pixel expert: `Expert.p_success` scores actions of a task (loaded by `expert.weights.load`).

`p_success(task_id, actions, action_space)` is the one interface the service uses (the Monte-Carlo
expert, `expert.mc.MonteCarloExpert`, has the same): actions in either PHYRE action space, validity
decided here once, and each p a function of (task, action) alone, never of what it was batched with
(`expert.fast` scores in padded passes).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import torch

from expert.fast import in_passes, pixel_logits
from expert.model import ExpertNet, SceneFeatures, observation
from expert.validity import valid_mask
from sim.phyre.actions import normalized_actions
from sim.phyre.tasks import load_scene

FEATURE_CACHE_SIZE = 512  # encoded scenes kept per Expert (LRU); ~100 KB each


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
        self, task_id: str, actions: np.ndarray, action_space: str = "normalized"
    ) -> np.ndarray:
        """Success probabilities (N, float64) of N x 3 actions; INVALID actions get 0.0.

        INVALID = out of range, ball outside the scene, or ball occluding a body (the simulator's
        rules, `expert.validity`). Each p is bitwise the same however the actions are grouped or
        ordered (`expert.fast.in_passes`). Unknown task ids raise `sim.errors.UnknownTaskError`;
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
