"""The expert gate in a worker: which model answers p for an `ExpertChoice`, loaded once, p cached.

The model of each registered expert is built by the function its registry entry names
(`service.registry.experts`, e.g. `service.work.experts:monte_carlo`); every model answers
`p_success(task_id, actions, action_space)`, and the action space, validity and PHYRE's action mapping
are the model's.
"""

from __future__ import annotations

import importlib
from collections import OrderedDict
from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np

from service.registry import experts
from service.registry.experts import LEARNED
from service.work.jobs import ExpertChoice

P_CACHE_SIZE = 65_536  # learned p values kept per worker, keyed by (split, task, space, action)


class ExpertUnavailableError(Exception):
    """The requested expert could not be loaded in this worker."""


@cache
def _builder(path: str) -> Callable[[ExpertChoice, Gate], Any]:
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


class Gate:
    """The experts of one worker process: the preloaded learned split, others built on first use."""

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
            self.learned_model(self.default_split)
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
        model = self._model(choice)
        actions = np.asarray(actions, dtype=np.float64).reshape(-1, 3)
        if not cache or choice.name != LEARNED:
            return np.asarray(model.p_success(task_id, actions, action_space))
        keys = [(choice.split or "", task_id, action_space, row.tobytes()) for row in actions]
        missing = [i for i, key in enumerate(keys) if key not in self._p_cache]
        if missing:
            fresh = model.p_success(task_id, actions[missing], action_space)
            for i, p in zip(missing, fresh, strict=True):
                self._p_cache[keys[i]] = float(p)
        out = np.asarray([self._p_cache[key] for key in keys], dtype=np.float64)
        while len(self._p_cache) > P_CACHE_SIZE:
            self._p_cache.popitem(last=False)
        return out

    def _model(self, choice: ExpertChoice) -> Any:
        kind = experts.EXPERTS.get(choice.name)
        if kind is None or kind.model is None:
            raise ExpertUnavailableError(f"expert {choice.name!r} has no model")
        try:
            return _builder(kind.model)(choice, self)
        except ImportError as exc:
            raise ExpertUnavailableError(f"expert {choice.name!r} is not available ({exc})") from None

    def learned_model(self, split: str) -> Any:
        """The shipped learned expert of a split, loaded once; a failure is remembered and raised.

        Raises:
            ExpertUnavailableError: the checkpoint is missing or broken.
        """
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
