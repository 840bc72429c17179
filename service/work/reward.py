"""The reward core of a worker: parse the completion once, simulate its action (or take the caller's
outcome), ask the chosen expert for p, score. The job arrives with its env, expert, split and preset
fixed at the edge (`service.http.edge`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from service.errors import ItemError, item_error
from service.work.jobs import HYBRID, LEARNED, OUTCOME, Done, ExpertChoice, RewardJob
from service.work.state import outcome_of, worker_state


def prepare_chunk(jobs: list[Any]) -> None:
    """Parse each reward item of a chunk once, and ask the learned expert once per (split, task).

    Items gated by the hybrid expert share that pass: their prior is the learned p (its rollouts are
    per action and run with the item).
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
        if job.expert.name in (LEARNED, HYBRID) and job.outcome is None and reasoning.action_error is None:
            learned = ExpertChoice(LEARNED, job.expert.split)  # the hybrid's prior is the learned p
            groups.setdefault((learned, job.task_id), []).append(reasoning.action)
    for (choice, task_id), actions in groups.items():
        try:
            state.gate.p_success(choice, task_id, np.asarray(actions), "pixel", cache=True)
        except Exception:  # each item then answers its own error
            continue


def run_reward(job: RewardJob) -> Done | ItemError:
    """A `/reward` item's answer (`score_job` shaped by `reward_value`), or its error."""
    scored = score_job(job)
    if isinstance(scored, ItemError):
        return scored
    return Done(reward_value(job, scored), rollouts=scored.rollouts, cache_hits=scored.cache_hits)


def reward_value(job: RewardJob, scored: Scored) -> dict[str, Any]:
    """The `/reward` answer of a scored item: the breakdown, the outcome's status, who gave p."""
    value = scored.breakdown.to_dict()
    value["status"] = scored.outcome.action_status
    value["invalid_reason"] = scored.outcome.invalid_reason
    value["expert"] = job.expert.name
    value["expert_split"] = job.expert.split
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
            outcome, hit = outcome_of(env, job.task_id, reasoning.action, "pixel", job.tool)
            rollouts, hits = int(not hit), int(hit)
    choice = job.expert
    if choice.name == OUTCOME:
        p = job.p
    elif choice.name == "none":
        p = 1.0
    elif choice.name == "sim":
        p = 1.0 if outcome.status is SimulationStatus.SOLVED else 0.0
    elif reasoning.action_error is not None or outcome.status in (None, SimulationStatus.INVALID):
        p = 0.0  # the gate is 0 without a valid, executed action: no expert call
    else:
        action = np.asarray([reasoning.action], dtype=np.float64)
        p = float(state.gate.p_success(choice, outcome.task_id, action, "pixel", cache=True)[0])
    try:
        breakdown = score_reasoning(reasoning, outcome, p, job.config, job.preset)
    except ValueError as exc:  # e.g. a non-finite number the edge let through: the item's error
        return item_error("bad_outcome", "outcome", f"outcome: {exc}")
    return Scored(breakdown, outcome, reasoning, rollouts, hits)

