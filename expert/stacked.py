"""The stacked expert: a pixel model's logit corrected by the object network, with its scorer and checkpoint.

p = sigmoid(z_base(task, a) + f(objects, a, template, task, z_base)), where z_base is a trained
pixel model (`expert.model.ExpertNet`, its calibrated logit) and f is `expert.objnet.ObjectNet`.
The checkpoint holds both networks, so it is self-contained. Tasks and templates the object network
never trained on are scored with its "unknown" embeddings (id 0).

A checkpoint may carry a `blend` weight w: the logit is then z_base + w·f, the average of the two
models' logits weighted (1 − w, w). On templates the object network never saw, its correction
over-reaches (it learned task and template specifics); w = 0.5 keeps the within-task ranking it adds
while the pixel model keeps the calibration across templates (`expert/README.md` has the numbers).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from expert.fast import ObjectScene, in_passes, object_logits, object_scene, pixel_logits
from expert.model import ExpertNet, ModelConfig, SceneFeatures, observation
from expert.objects import SceneArrays, scene_arrays
from expert.objnet import ObjectConfig, ObjectNet
from expert.validity import valid_mask
from sim.phyre.actions import normalized_actions
from sim.phyre.tasks import TEMPLATES, load_scene

KIND = "stacked-objects"
FEATURE_CACHE_SIZE = 512


class Vocabulary:
    """Template and task ids -> embedding rows (0 = unknown)."""

    def __init__(self, task_ids: tuple[str, ...]) -> None:
        self.task_ids = tuple(task_ids)
        self._task = {t: i + 1 for i, t in enumerate(self.task_ids)}
        known = {t[:5] for t in self.task_ids}
        self._template = {t: i + 1 for i, t in enumerate(TEMPLATES) if t in known}

    def task(self, task_id: str) -> int:
        """Embedding row of a task (0 when not trained on)."""
        return self._task.get(task_id, 0)

    def template(self, task_id: str) -> int:
        """Embedding row of a task's template (0 when no task of it was trained on)."""
        return self._template.get(task_id[:5], 0)


def base_logits(base: ExpertNet, offset: float, features: SceneFeatures, actions: torch.Tensor) -> torch.Tensor:
    """Calibrated logits (A) of the pixel model for A x 3 actions of one encoded scene."""
    return base.score(features, actions[None])[0] + offset


class StackedExpert:
    """The scorer: same interface as `expert.scorer.Expert` (`p_success(task_id, actions)`)."""

    def __init__(self, base: ExpertNet, base_offset: float, net: ObjectNet, vocab: Vocabulary, split: str,
                 device: str = "cpu", blend: float = 1.0) -> None:
        self.base = base.eval()
        self.blend = blend
        self.base_offset = base_offset
        self.net = net.eval()
        self.vocab = vocab
        self.split = split
        self.device = device
        self._features: OrderedDict[str, tuple] = OrderedDict()

    @torch.no_grad()
    def features(self, task_id: str) -> tuple[SceneFeatures, ObjectScene]:
        """Encoded scene and the object network's per-scene part of a task (LRU-cached)."""
        if task_id in self._features:
            self._features.move_to_end(task_id)
            return self._features[task_id]
        scene = load_scene(task_id)
        enc = self.base.encode(torch.from_numpy(observation(scene))[None].to(self.device))
        arrays = SceneArrays.stack([scene_arrays(scene)]).index(torch.tensor([0]))
        item = (enc, object_scene(self.net, arrays, self.vocab.template(task_id), self.vocab.task(task_id)))
        self._features[task_id] = item
        if len(self._features) > FEATURE_CACHE_SIZE:
            self._features.popitem(last=False)
        return item

    def _logits(self, item: tuple[SceneFeatures, ObjectScene], actions: torch.Tensor) -> torch.Tensor:
        enc, objects = item
        base = pixel_logits(self.base, enc, actions) + self.base_offset
        stacked = object_logits(self.net, objects, actions, base)
        return stacked if self.blend == 1.0 else base + self.blend * (stacked - base)

    @torch.inference_mode()
    def logits(self, task_id: str, actions: np.ndarray) -> torch.Tensor:
        """Calibrated logits of valid actions (no validity check); bitwise the same however grouped."""
        item = self.features(task_id)
        chosen = torch.from_numpy(np.asarray(actions, dtype=np.float32).reshape(-1, 3))
        return in_passes(chosen, lambda part: self._logits(item, part))

    @torch.inference_mode()
    def p_success(
        self, task_id: str, actions: np.ndarray, action_space: str = "normalized"
    ) -> np.ndarray:
        """Success probabilities (N, float64); INVALID actions get 0.0 (as `expert.scorer.Expert.p_success`)."""
        actions = normalized_actions(actions, action_space)
        out = np.zeros(len(actions), dtype=np.float64)
        valid = valid_mask(load_scene(task_id), np.nan_to_num(actions, nan=-1.0))
        if valid.any():
            item = self.features(task_id)
            chosen = torch.from_numpy(actions[valid]).float()
            p = in_passes(chosen, lambda part: torch.sigmoid(self._logits(item, part)))
            out[valid] = p.double().numpy()
        return out


def _half(state: dict) -> dict:
    return {k: (v.half() if v.is_floating_point() else v) for k, v in state.items()}


def _full(state: dict) -> dict:
    return {k: (v.float() if v.is_floating_point() else v) for k, v in state.items()}


def save(path: Path, base: ExpertNet, base_offset: float, net: ObjectNet, vocab: Vocabulary, meta: dict,
         blend: float = 1.0) -> None:
    """One self-contained checkpoint (float16 weights)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"kind": KIND, "version": 1, "base_config": asdict(base.config), "base_state": _half(base.state_dict()),
                "base_offset": base_offset, "config": asdict(net.config), "state_dict": _half(net.state_dict()),
                "task_ids": list(vocab.task_ids), "meta": meta, "blend": blend}, path)


def with_blend(source: Path, out: Path, blend: float) -> None:
    """A copy of a stacked checkpoint whose p uses `blend` (the networks are unchanged)."""
    data = torch.load(source, map_location="cpu", weights_only=True)
    if data.get("kind") != KIND:
        raise ValueError(f"{source} is not a stacked checkpoint")
    if not 0.0 <= blend <= 1.0:
        raise ValueError(f"blend must lie in [0, 1], not {blend}")
    data["blend"] = float(blend)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(data, out)


def load(data: dict, split: str, device: str = "cpu") -> StackedExpert:
    """A StackedExpert from a loaded checkpoint dict."""
    base = ExpertNet(ModelConfig(**data["base_config"]))
    base.load_state_dict(_full(data["base_state"]))
    net = ObjectNet(ObjectConfig(**data["config"]))
    net.load_state_dict(_full(data["state_dict"]))
    return StackedExpert(base.to(device), float(data["base_offset"]), net.to(device),
                         Vocabulary(tuple(data["task_ids"])), split, device, float(data.get("blend", 1.0)))
