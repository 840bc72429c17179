"""The learned expert's splits: one shipped checkpoint per training split, and the names that pick one.

A checkpoint is trained on all PHYRE templates (`full`) or on the training templates of one of the
paper's three cross-task splits (`cross1`...). A side of a paper split (`cross1-train`, `cross1-test`)
names that split's expert: the one whose training never saw `cross1-test`.
"""

from __future__ import annotations

from sim.phyre.tasks import TRAINING_SPLITS

EXPERT_SPLITS: tuple[str, ...] = TRAINING_SPLITS  # the shipped checkpoints (`expert.weights.SPLITS`)
SIDES = ("train", "test")
# Every name a request's `expert_split` takes.
SPLIT_NAMES: tuple[str, ...] = EXPERT_SPLITS + tuple(
    f"{split}-{side}" for split in EXPERT_SPLITS if split != "full" for side in SIDES
)


def checkpoint_of(name: str) -> str:
    """The checkpoint a split name picks: `cross1-test` -> `cross1`."""
    return name.partition("-")[0]
