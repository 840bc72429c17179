"""The hybrid expert: the learned p refined by a few jittered rollouts.

The learned p is read as a Beta prior worth `prior` rollouts (Beta(prior * p, prior * (1 - p))); K
jittered copies of the action (exactly the Monte-Carlo expert's, `expert.mc`) are then rolled out and s
of them solve, so p is the posterior mean

    p_hybrid = (prior * p_learned + s) / (prior + K).

With prior 2 and K = 4 it ranks held-out actions as well as the MC expert with K = 16 at a quarter of
its rollouts (`expert/README.md`, "Learned vs MC"). prior = 0 is the MC expert; K = 0 the learned one.
An INVALID action scores 0.0 (the learned p and s are both 0 for it). Deterministic: the copies come
from `expert.mc.jittered(action, K, seed, sigma)` and the learned p of an action is the same however
it is batched, so p depends on neither batching nor call order. Cost: K rollouts per valid action plus the learned pass.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from expert.mc import MC_SEED, MC_SIGMA, solved_copies
from expert.validity import valid_mask
from sim.phyre.actions import normalized_actions
from sim.phyre.tasks import load_scene

HYBRID_K = 4  # rollouts per action
HYBRID_PRIOR = 2.0  # the learned p's weight, in rollouts


class HybridExpert:
    """The learned expert's p as a prior, updated by K jittered rollouts; `p_success` as `expert.Expert`'s.

    Attributes:
        learned: the learned expert (`expert.Expert` or a stacked one): anything with `p_success`.
        k: jittered copies (rollouts) per action.
        sigma: jitter std in normalised units.
        prior: weight of the learned p, in rollouts.
        seed: seed of the jitter.
    """

    def __init__(
        self, learned: Any, k: int = HYBRID_K, sigma: float = MC_SIGMA, prior: float = HYBRID_PRIOR,
        seed: int = MC_SEED,
    ) -> None:
        if k < 0 or not math.isfinite(prior) or prior < 0 or k + prior <= 0:
            raise ValueError(f"hybrid expert: need k >= 0, a finite prior >= 0 and k + prior > 0 "
                             f"(got k={k}, prior={prior})")
        self.learned, self.k, self.sigma, self.prior, self.seed = learned, k, sigma, prior, seed

    @property
    def split(self) -> str | None:
        """The learned part's split (`full`, `cross1`...)."""
        return getattr(self.learned, "split", None)

    def p_success(
        self, task_id: str, actions: np.ndarray, action_space: str = "normalized"
    ) -> np.ndarray:
        """p of each of N x 3 actions (float64); INVALID actions get 0.0.

        Raises:
            sim.errors.BadActionError: an unknown action space, or rows that are not [x, y, r].
            sim.errors.UnknownTaskError: an unknown task id.
        """
        normalized = normalized_actions(actions, action_space)
        learned = np.asarray(self.learned.p_success(task_id, actions, action_space))
        valid = valid_mask(load_scene(task_id), np.nan_to_num(normalized, nan=-1.0))
        solved = np.zeros(len(normalized), dtype=np.float64)
        for i in np.flatnonzero(valid):
            solved[i] = solved_copies(task_id, normalized[i], self.k, self.seed, self.sigma)
        return np.where(valid, (self.prior * learned + solved) / (self.prior + self.k), 0.0)
