"""The shipped checkpoints: `load(split)` -> the split's expert, `load_path(path)` for any checkpoint file.

A checkpoint is a pixel model (`expert.scorer.Expert`) or a stacked one (`expert.stacked.StackedExpert`,
told apart by its `kind`); both answer `p_success(task_id, actions, action_space, block)`.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import torch

from expert import stacked
from expert.model import load_checkpoint
from expert.scorer import Expert
from sim.phyre.tasks import TRAINING_SPLITS

WEIGHTS_DIR = Path(__file__).parent / "weights"
SPLITS = TRAINING_SPLITS  # one shipped checkpoint per training split (paper: full and three splits)
ENVS = ("phyre",)  # the environments the shipped experts are trained on


def weights_path(split: str) -> Path:
    """Path of a shipped checkpoint; unknown splits raise ValueError naming the known ones."""
    if split not in SPLITS:
        raise ValueError(f"unknown expert split {split!r}; known: {', '.join(SPLITS)}")
    return WEIGHTS_DIR / f"{split}.pt"


@cache
def load(split: str = "full", device: str = "cpu") -> Expert | stacked.StackedExpert:
    """The shipped expert of a split (full, cross1, cross2, cross3), loaded once per process."""
    return load_path(weights_path(split), split, device)


def load_path(path: Path, split: str = "custom", device: str = "cpu") -> Expert | stacked.StackedExpert:
    """An expert from any checkpoint file (not cached); stacked checkpoints give a `StackedExpert`."""
    raw = torch.load(path, map_location=device, weights_only=True)
    if raw.get("kind") == stacked.KIND:
        return stacked.load(raw, split, device)
    model, data = load_checkpoint(path, device)
    return Expert(model, float(data["logit_offset"]), split, device)
