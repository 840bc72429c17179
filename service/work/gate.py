"""The expert gate in a worker: which model answers p for an `ExpertChoice`, loaded once, p cached.

Every expert has one interface, `p_success(task_id, actions, action_space, block)` (`expert.Expert`,
`expert.MonteCarloExpert`, `expert.HybridExpert`): the action space, validity and PHYRE's action mapping
are the expert's.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from service.work.jobs import HYBRID, LEARNED, MONTE_CARLO, ExpertChoice

# The block the gate passes to every expert's `p_success`. The learned scorers are batch-independent on
# their own (`expert.fast` pads each pass to a multiple of 64 rows), so it is the common interface's
# argument here, kept so that any expert that does need fixed shapes gets them.
EXPERT_BLOCK = 64
P_CACHE_SIZE = 65_536  # learned p values kept per worker, keyed by (split, task, space, action)


class ExpertUnavailableError(Exception):
    """The requested expert could not be loaded in this worker."""


class Gate:
    """The experts of one worker process: the preloaded learned split, others loaded on first use."""

    def __init__(self, default_split: str) -> None:
        self.default_split = default_split
        self._learned: dict[str, Any] = {}
        self._errors: dict[str, str] = {}
        self._p_cache: OrderedDict[tuple[str, str, str, bytes], float] = OrderedDict()

    def preload(self) -> str:
        """Load the default learned split; "ok" or why it failed (shown by /readyz)."""
        if not self.default_split:
            return "not loaded (no expert split)"
        try:
            self._model(ExpertChoice(LEARNED, self.default_split))
        except ExpertUnavailableError as exc:
            return str(exc)
        return "ok"

    def p_success(
        self, choice: ExpertChoice, task_id: str, actions: np.ndarray, action_space: str, cache: bool = False
    ) -> np.ndarray:
        """p of each action (N x 3) under the chosen expert; with `cache`, learned p are kept per action.

        Raises:
            ExpertUnavailableError: the expert cannot be loaded here.
            sim.errors.SimError: unknown task, unknown action space.
        """
        model = self._model(choice, cache)
        actions = np.asarray(actions, dtype=np.float64).reshape(-1, 3)
        if not cache or choice.name != LEARNED:
            return np.asarray(model.p_success(task_id, actions, action_space, block=EXPERT_BLOCK))
        keys = [(choice.split or "", task_id, action_space, row.tobytes()) for row in actions]
        missing = [i for i, key in enumerate(keys) if key not in self._p_cache]
        if missing:
            fresh = model.p_success(task_id, actions[missing], action_space, block=EXPERT_BLOCK)
            for i, p in zip(missing, fresh, strict=True):
                self._p_cache[keys[i]] = float(p)
        out = np.asarray([self._p_cache[key] for key in keys], dtype=np.float64)
        while len(self._p_cache) > P_CACHE_SIZE:
            self._p_cache.popitem(last=False)
        return out

    def _model(self, choice: ExpertChoice, cache: bool = False) -> Any:
        if choice.name == LEARNED:
            return self._learned_model(choice.split or self.default_split)
        if choice.name == HYBRID:
            learned = ExpertChoice(LEARNED, choice.split or self.default_split)
            try:
                self._learned_model(learned.split or "")
                from expert import HybridExpert
            except (ExpertUnavailableError, ImportError) as exc:
                raise ExpertUnavailableError(f"expert 'hybrid' is not available: {exc}") from None
            learned_p = _GateLearned(self, learned, cache)  # its learned p through this gate's p cache
            return HybridExpert(learned_p, k=choice.k, sigma=choice.sigma, prior=choice.prior)
        if choice.name != MONTE_CARLO:
            raise ExpertUnavailableError(f"expert {choice.name!r} has no model")
        try:
            from expert import MonteCarloExpert
        except ImportError as exc:
            raise ExpertUnavailableError(f"expert 'mc' is not available ({exc})") from None
        return MonteCarloExpert(k=choice.k, sigma=choice.sigma)

    def _learned_model(self, split: str) -> Any:
        """The shipped learned expert of a split, loaded once; a failure is remembered and raised."""
        if split in self._errors:
            raise ExpertUnavailableError(self._errors[split])
        if split not in self._learned:
            try:
                import torch

                torch.set_num_threads(1)
                import expert

                self._learned[split] = expert.load(split=split)
            except Exception as exc:  # a missing or broken checkpoint: the item's error, not a crash
                self._errors[split] = (
                    f"expert 'dqn' split {split!r} cannot be loaded ({type(exc).__name__}: {exc}); "
                    f"use expert 'sim' or 'none'"
                )
                raise ExpertUnavailableError(self._errors[split]) from None
        return self._learned[split]


class _GateLearned:
    """A split's learned expert as the gate serves it (from its p cache when asked): the hybrid's prior.

    A chunk's reward items then share one learned pass per (split, task) (`prepare_chunk`), and the
    hybrid's learned p is bitwise the `dqn` expert's.
    """

    def __init__(self, gate: Gate, choice: ExpertChoice, cache: bool) -> None:
        self.gate, self.choice, self.cache = gate, choice, cache
        self.split = choice.split

    def p_success(
        self, task_id: str, actions: np.ndarray, action_space: str = "normalized", block: int | None = None
    ) -> np.ndarray:
        """The learned p (the gate scores in blocks of `EXPERT_BLOCK` whatever `block` says)."""
        return self.gate.p_success(self.choice, task_id, actions, action_space, cache=self.cache)
