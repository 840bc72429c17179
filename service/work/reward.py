"""The reward core of a worker: parse the completion once, simulate its action (or take the caller's
outcome), ask the chosen expert for p, score. The job arrives with its env, expert, split and preset
fixed at the edge (`service.http.edge`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from service.errors import ItemError, item_error
from service.registry import experts
from service.registry.experts import LEARNED, OUTCOME
from service.work.jobs import Done, Encoded, ExpertChoice, RewardJob
from service.work.state import outcome_of, worker_state

# A completion's `<action>` is in the prompt's image pixels (every env's prompt asks for it so).
COMPLETION_SPACE = "pixel"


def prepare_chunk(jobs: list[Any]) -> None:
    """Parse each reward item of a chunk once, and ask the learned expert once per (split, task).

    Every expert that reads the learned model (`learned` in the registry: the hybrid's prior) shares that
    pass; rollouts are per action and run with the item.
    """
    from service.vaora import parse

    state = worker_state()
    state.parsed.clear()
    groups: dict[tuple[Any, str], list[tuple[float, float, float]]] = {}
    for job in jobs:
        if job.kind != "reward":
            continue
        reasoning = parse(job.completion, job.config)
        state.parsed[id(job)] = reasoning
        kind = experts.EXPERTS.get(job.expert.name)
        if kind is not None and kind.learned and job.outcome is None and reasoning.action_error is None:
            learned = ExpertChoice(LEARNED, job.expert.split)
            groups.setdefault((learned, job.task_id), []).append(reasoning.action)
    for (choice, task_id), actions in groups.items():
        try:
            state.gate.p_success(choice, task_id, np.asarray(actions), COMPLETION_SPACE, cache=True)
        except Exception:  # each item then answers its own error
            continue


def expert_rollouts(choice: ExpertChoice, actions: int) -> int:
    """Rollouts the chosen expert ran for `actions` actions (K each for Monte-Carlo and hybrid, else 0)."""
    kind = experts.EXPERTS.get(choice.name)
    setting = None if kind is None else kind.rollouts
    return 0 if setting is None else actions * int(choice.option(setting))


def run_reward(job: RewardJob) -> Done | ItemError:
    """A `/reward` item's answer (`score_job` shaped by `reward_value`), or its error."""
    scored = score_job(job)
    if isinstance(scored, ItemError):
        return scored
    return Done(Encoded.of(reward_value(job, scored)), rollouts=scored.rollouts, cache_hits=scored.cache_hits)


def outcome_value(outcome: Any, action: Any = None, space: str | None = None) -> dict[str, Any]:
    """The `/simulate` answer of an outcome (also `/feedback`'s `outcome`): its JSON, `status` its action's,
    `action_space` the space `action` was read in and, for an out-of-range action, `action_space_hint`."""
    from sim.action_spaces import other_space_hint

    import sim

    value = outcome.to_dict()
    value["status"] = value["action_status"]
    value["engine"] = getattr(sim.get(outcome.env), "engine_name", None)
    if space is not None:
        value["action_space"] = space
        if outcome.invalid_reason == "out_of_range":
            value["action_space_hint"] = other_space_hint(outcome.env, space, action)
    return value


def reward_value(job: RewardJob, scored: Scored) -> dict[str, Any]:
    """The `/reward` answer of a scored item: the breakdown, the outcome's status, who gave p."""
    value = scored.breakdown.to_dict()
    value["status"] = scored.outcome.action_status
    value["invalid_reason"] = scored.outcome.invalid_reason
    value["expert"] = job.expert.name
    value["expert_split"] = job.expert.split
    value["action_space"] = "pixel"  # a completion's <action> is the prompt's [x, y, r] in image pixels
    return value


@dataclass(frozen=True, slots=True)
class Scored:
    """One reward item's parts: its breakdown, the outcome it was scored against, and what it cost."""

    breakdown: Any  # service.vaora.RewardBreakdown
    outcome: Any  # sim.outcome.Outcome
    reasoning: Any  # service.vaora.Reasoning
    rollouts: int
    cache_hits: int


def score_job(job: RewardJob) -> Scored | ItemError:
    """Parse (once per chunk), simulate or take the caller's outcome, ask the chosen expert for p, score."""
    import sim
    from service.vaora import parse, score_reasoning
    from service.vaora.executed import executed_outcome
    from sim.events import build_outcome
    from sim.outcome import SimulationStatus

    state = worker_state()
    reasoning = state.parsed.pop(id(job), None) or parse(job.completion, job.config)
    rollouts = hits = 0
    outcome = job.outcome
    if outcome is None:
        env = sim.get(job.env)
        if reasoning.action_error is not None:  # nothing to run: the gate is 0 whatever p says
            outcome = build_outcome(env.scene(job.task_id), None, None)
        else:
            outcome, hit = outcome_of(env, job.task_id, reasoning.action, COMPLETION_SPACE, job.tool)
            rollouts, hits = int(not hit), int(hit)
    else:  # the caller's outcome counts only for the completion's own action
        outcome = executed_outcome(reasoning, outcome)
    choice = job.expert
    kind = None if choice.name == OUTCOME else experts.get(choice.name)
    if kind is None:
        p = job.p
    elif kind.of_outcome is not None:
        p = kind.of_outcome(outcome)
    elif reasoning.action_error is not None or outcome.status in (None, SimulationStatus.INVALID):
        p = 0.0  # the gate is 0 without a valid, executed action: no expert call
    else:
        action = np.asarray([reasoning.action], dtype=np.float64)
        p = float(state.gate.p_success(choice, outcome.task_id, action, COMPLETION_SPACE, cache=True)[0])
        rollouts += expert_rollouts(choice, 1)  # the Monte-Carlo or hybrid expert's own
    try:
        breakdown = score_reasoning(reasoning, outcome, p, job.config, job.preset)
    except ValueError as exc:  # e.g. a non-finite number the edge let through: the item's error
        return item_error("bad_outcome", "outcome", f"outcome: {exc}")
    return Scored(breakdown, outcome, reasoning, rollouts, hits)

