"""A toy expert and a toy environment, each in its own module as a new one would be (tests/test_registry.py).

The toy expert's p is 0.25 for every action; the toy environment is the first three PHYRE tasks under
another name.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.phyre import PhyreEnvironment

TOY_P = 0.25


class ToyModel:
    """The toy expert's model of the task."""

    def p_success(self, task_id: str, actions: np.ndarray, action_space: str = "normalized") -> np.ndarray:
        """0.25 for every action."""
        return np.full(len(np.asarray(actions).reshape(-1, 3)), TOY_P)


def build(choice: Any, gate: Any) -> ToyModel:
    """The toy expert's model (a registry entry's `model`)."""
    return ToyModel()


class ToyEnvironment(PhyreEnvironment):
    """Three PHYRE tasks as an environment of its own."""

    name = "toyenv"

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """The first three PHYRE tasks."""
        return super().task_ids()[:3]
