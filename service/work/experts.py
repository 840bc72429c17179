"""The models behind the registered experts (`service.registry.experts`), built in a worker by the gate.

Each is `build(choice, gate) -> model` with `model.p_success(task_id, actions, action_space)`; the
action space, validity and PHYRE's action mapping are the model's (`expert.Expert`,
`expert.MonteCarloExpert`, `expert.HybridExpert`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from service.registry.experts import LEARNED
from service.work.gate import ExpertUnavailableError, Gate
from service.work.jobs import ExpertChoice


def learned(choice: ExpertChoice, gate: Gate) -> Any:
    """The shipped learned expert of the choice's split (loaded once per worker by the gate)."""
    return gate.learned_model(choice.split or gate.default_split)


def monte_carlo(choice: ExpertChoice, gate: Gate) -> Any:
    """K jittered rollouts per action (`mc_k`, `mc_sigma`)."""
    from expert import MonteCarloExpert

    return MonteCarloExpert(k=int(choice.option("mc_k")), sigma=choice.option("mc_sigma"))


def hybrid(choice: ExpertChoice, gate: Gate) -> Any:
    """The learned p (through the gate's p cache) as a prior, refined by K jittered rollouts."""
    from expert import HybridExpert

    prior = ExpertChoice(LEARNED, choice.split or gate.default_split)
    try:
        gate.learned_model(prior.split or "")
    except ExpertUnavailableError as exc:
        raise ExpertUnavailableError(f"expert 'hybrid' is not available: {exc}") from None
    return HybridExpert(_GateLearned(gate, prior), k=int(choice.option("hybrid_k")),
                        sigma=choice.option("mc_sigma"), prior=choice.option("hybrid_prior"))


class _GateLearned:
    """A split's learned expert as the gate serves it (from its p cache): the hybrid's prior.

    A chunk's reward items then share one learned pass per (split, task) (`service.work.reward.prepare_chunk`),
    and the hybrid's learned p is bitwise the `dqn` expert's.
    """

    def __init__(self, gate: Gate, choice: ExpertChoice) -> None:
        self.gate, self.choice = gate, choice
        self.split = choice.split

    def p_success(self, task_id: str, actions: np.ndarray, action_space: str = "normalized") -> np.ndarray:
        """The learned p of each action, from the gate's cache when it was asked before."""
        return self.gate.p_success(self.choice, task_id, actions, action_space, cache=True)
