"""The experts that give a reward item its gate p: one `ExpertKind` per name, in `EXPERTS`.

An expert is either a model of the task, asked for p of the item's action (`model`: "module:function",
imported in the worker on first use, called with (choice, gate) and returning an object with
`p_success(task_id, actions, action_space)`), or a function of the item's outcome (`of_outcome`).
Everything that lists experts (settings, request schemas, the edge, the gate, /readyz, /limits, the
viewer, the CLIs) reads this registry; adding one is its own module plus one line in `EXPERTS` (or a
`register` call).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sim.outcome import Outcome, SimulationStatus

# The environments the shipped experts are trained on (`expert.weights.ENVS`); items of other envs
# that name no expert are gated by "sim".
MODEL_ENVS = ("phyre",)
LEARNED = "dqn"  # the learned expert: its p is cached per action and is the hybrid's prior
OUTCOME = "outcome"  # not a registered expert: p comes with the caller's own outcome
FALLBACK = "sim"  # the expert of an item that names none, when the default one does not cover its env


@dataclass(frozen=True, slots=True)
class ExpertKind:
    """One expert.

    Attributes:
        name: its wire name (`expert` of a request, `VAORA_EXPERT`).
        help: one line for `--help`, the docs and /limits.
        model: "module:function" building its model of the task in a worker (None: p is `of_outcome`).
        of_outcome: p from the item's outcome alone, for experts without a model.
        learned: it reads the shipped learned expert of a split (`expert_split`; /readyz checks it loaded).
        envs: the environments it covers (None: every one).
        settings: the `Settings` fields it is built from (carried in `ExpertChoice.options`).
        rollouts: the setting that says how many rollouts it runs per scored action (its cost), if any.
    """

    name: str
    help: str
    model: str | None = None
    of_outcome: Callable[[Outcome], float] | None = None
    learned: bool = False
    envs: tuple[str, ...] | None = None
    settings: tuple[str, ...] = ()
    rollouts: str | None = None

    def covers(self, env: str) -> bool:
        """True when this expert can gate an item of `env`."""
        return self.envs is None or env in self.envs

    def describe(self) -> dict[str, Any]:
        """The JSON a client reads (`GET /limits`): what it needs and what it costs."""
        return {"help": self.help, "model": self.model is not None, "learned": self.learned,
                "envs": None if self.envs is None else list(self.envs), "settings": list(self.settings),
                "rollouts_setting": self.rollouts}


def _solved(outcome: Outcome) -> float:
    return 1.0 if outcome.status is SimulationStatus.SOLVED else 0.0


def _one(outcome: Outcome) -> float:
    return 1.0


EXPERTS: dict[str, ExpertKind] = {kind.name: kind for kind in (
    ExpertKind("dqn", "the shipped learned expert (r_DQN) of a split", model="service.work.experts:learned",
               learned=True, envs=MODEL_ENVS),
    ExpertKind("mc", "Monte-Carlo: the share of K jittered rollouts that solve",
               model="service.work.experts:monte_carlo",
               envs=MODEL_ENVS, settings=("mc_k", "mc_sigma"), rollouts="mc_k"),
    ExpertKind("hybrid", "the learned p as a prior refined by K jittered rollouts",
               model="service.work.experts:hybrid",
               learned=True, envs=MODEL_ENVS, settings=("hybrid_k", "mc_sigma", "hybrid_prior"), rollouts="hybrid_k"),
    ExpertKind("sim", "1 when the item's own rollout solves the task, else 0", of_outcome=_solved),
    ExpertKind("none", "1: the reward without a gate", of_outcome=_one),
)}


def register(kind: ExpertKind) -> None:
    """Add an expert (before the settings and schemas are imported: they read the names once)."""
    if kind.name in EXPERTS or kind.name == OUTCOME:
        raise ValueError(f"expert {kind.name!r} is registered already")
    if (kind.model is None) == (kind.of_outcome is None):
        raise ValueError(f"expert {kind.name!r}: give exactly one of `model` and `of_outcome`")
    EXPERTS[kind.name] = kind


def names() -> tuple[str, ...]:
    """Every expert's name, in registry order."""
    return tuple(EXPERTS)


def model_names() -> tuple[str, ...]:
    """The experts with a model of the task (the ones `/dqn` answers for)."""
    return tuple(name for name, kind in EXPERTS.items() if kind.model is not None)


def get(name: str) -> ExpertKind:
    """The expert called `name`.

    Raises:
        KeyError: no such expert.
    """
    return EXPERTS[name]
