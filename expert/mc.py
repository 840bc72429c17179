"""The Monte-Carlo expert: p = fraction of K jittered copies of an action that solve the task.

Jitter: each copy adds independent N(0, MC_SIGMA^2) noise to x, y and r in PHYRE-normalised space
(MC_SIGMA = 0.02: about 5 px of position and 0.6 px of radius), clipped to [0, 1]. A copy that is
INVALID (ball outside the scene or occluding a body) counts as a failure. An INVALID action itself
scores 0.0 without any rollout. The noise comes from `np.random.default_rng(seed)`, so the same
(task, action, k, seed) always gives the same p. Cost: k rollouts (~3-10 ms each on one core).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from expert.cache import SOLVED, statuses_of
from expert.validity import valid_mask
from sim.phyre.actions import normalized_actions
from sim.phyre.tasks import load_scene

MC_SIGMA = 0.02  # jitter std in normalised units; 0.02 * 255 = 5.1 px, 0.02 * 30 = 0.6 px radius
MC_K = 16  # default number of jittered copies
MC_SEED = 0  # default seed of the jitter


def jittered(
    action: Sequence[float], k: int = MC_K, seed: int = MC_SEED, sigma: float = MC_SIGMA
) -> np.ndarray:
    """The k jittered copies (k x 3) of an action."""
    rng = np.random.default_rng(seed)
    base = np.asarray(action, dtype=np.float64).reshape(1, 3)
    return np.clip(base + rng.normal(0.0, sigma, size=(k, 3)), 0.0, 1.0)


def solved_copies(
    task_id: str, action: Sequence[float], k: int = MC_K, seed: int = MC_SEED, sigma: float = MC_SIGMA
) -> int:
    """How many of the `k` jittered copies of `action` solve `task_id` (0 for an INVALID action)."""
    scene = load_scene(task_id)
    if k <= 0 or not valid_mask(scene, np.asarray(action, dtype=np.float64).reshape(1, 3))[0]:
        return 0
    copies = jittered(action, k, seed, sigma)
    ok = valid_mask(scene, copies)
    return int(np.sum(statuses_of(task_id, copies[ok]) == SOLVED)) if ok.any() else 0


def mc_p_success(
    task_id: str, action: Sequence[float], k: int = MC_K, seed: int = MC_SEED, sigma: float = MC_SIGMA
) -> float:
    """Fraction of `k` jittered copies of `action` that solve `task_id` (0.0 for an INVALID action)."""
    return solved_copies(task_id, action, k, seed, sigma) / k if k > 0 else 0.0


class MonteCarloExpert:
    """The Monte-Carlo expert behind the same interface as `expert.Expert.p_success`.

    Attributes:
        k: jittered copies (rollouts) per action.
        sigma: jitter std in normalised units.
        seed: seed of the jitter.
    """

    split = None  # not trained: no split

    def __init__(self, k: int = MC_K, sigma: float = MC_SIGMA, seed: int = MC_SEED) -> None:
        self.k, self.sigma, self.seed = k, sigma, seed

    def p_success(
        self, task_id: str, actions: np.ndarray, action_space: str = "normalized"
    ) -> np.ndarray:
        """p of each of N x 3 actions (one jittered batch of rollouts per action).

        Raises:
            sim.errors.BadActionError: an unknown action space.
        """
        normalized = normalized_actions(actions, action_space)
        return np.asarray(
            [mc_p_success(task_id, row, self.k, self.seed, self.sigma) for row in normalized], dtype=np.float64
        )
