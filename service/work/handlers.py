"""The per-item work of a worker: preload (`init_worker`), then `run_job` (errors as values).

One straight flow per reward item: parse the completion once, simulate its action (or take the
caller's outcome), ask the chosen expert for p, score. Nothing about the item is decided here: the
job arrives with its env, expert, split and preset fixed at the edge (`service.edge`).
"""

from __future__ import annotations

import os
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from service.errors import ItemError, from_sim_error, item_error
from service.work.craft import run_craft_reward
from service.work.gate import ExpertUnavailableError, Gate
from service.work.jobs import (
    HYBRID,
    LEARNED,
    OUTCOME,
    DqnJob,
    Done,
    ExpertChoice,
    RenderJob,
    RewardJob,
    SimulateJob,
    WorkerSpec,
)


@dataclass(eq=False)
class _WorkerState:
    spec: WorkerSpec
    gate: Gate
    outcomes: OrderedDict = field(default_factory=OrderedDict)
    parsed: dict[int, Any] = field(default_factory=dict)  # id(job) -> Reasoning, for the current chunk


_STATE: _WorkerState | None = None  # this process's preloaded state (one per worker process)


def init_worker(spec: WorkerSpec) -> dict[str, Any]:
    """Preload a worker: tasks of every env in `spec.envs`, then the expert. Returns what loaded.

    Raises:
        sim.errors.UnknownEnvironmentError: an env in the spec does not exist.
    """
    global _STATE
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per worker: no torch thread pools
    os.environ.setdefault("MKL_NUM_THREADS", "1")
    import sim

    tasks = {}
    for name in spec.envs:
        env = sim.get(name)
        ids = env.task_ids()
        if ids:
            env.scene(ids[0])
        tasks[name] = len(ids)
    state = _WorkerState(spec=spec, gate=Gate(spec.expert_split))
    _STATE = state
    return {"tasks": tasks, "expert": {LEARNED: state.gate.preload()}}


def pool_error(code: str, message: str) -> ItemError:
    """The pool's own failures (crash, timeout, shutdown, internal) as ItemErrors."""
    return item_error(code, "request", message)


def run_job(job: Any) -> Done | ItemError:
    """Run one job; every failure comes back as an ItemError, never an exception."""
    from sim.errors import SimError

    try:
        return _HANDLERS[job.kind](job)
    except SimError as exc:
        return from_sim_error(exc)
    except ExpertUnavailableError as exc:
        return item_error("expert_unavailable", "expert", str(exc))


def prepare_chunk(jobs: list[Any]) -> None:
    """Parse each reward item of a chunk once, and ask the learned expert once per (split, task).

    Items gated by the hybrid expert share that pass: their prior is the learned p (its rollouts are
    per action and run with the item).
    """
    from service.vaora import parse

    state = _state()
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


# ---------------------------------------------------------------------- handlers
def _state() -> _WorkerState:
    if _STATE is None:  # used in-process without a pool: preload lazily, nothing but PHYRE
        init_worker(WorkerSpec(envs=("phyre",)))
    assert _STATE is not None
    return _STATE


def _outcome(env: Any, task_id: str, action: Any, action_space: str, tool: str | None) -> tuple[Any, bool]:
    """The outcome of an action, from this worker's cache when it ran before. Returns (outcome, hit)."""
    state = _state()
    key = (env.name, task_id, tuple(float(v) for v in action), action_space, tool)
    hit = state.outcomes.get(key)
    if hit is not None:
        state.outcomes.move_to_end(key)
        return hit, True
    outcome = env.simulate(task_id, action, action_space, tool=tool)
    if state.spec.cache_size > 0:
        state.outcomes[key] = outcome
        if len(state.outcomes) > state.spec.cache_size:
            state.outcomes.popitem(last=False)
    return outcome, False


def _simulate(job: SimulateJob) -> Done:
    import sim

    env = sim.get(job.env)
    outcome, hit = _outcome(env, job.task_id, job.action, job.action_space or env.action_spaces[0], job.tool)
    value = outcome.to_dict()
    value["status"] = value["action_status"]
    return Done(value, rollouts=0 if hit else 1, cache_hits=int(hit))


def _render(job: RenderJob) -> Done:
    import sim

    env = sim.get(job.env)
    space = job.action_space or env.action_spaces[0]
    if job.fmt == "png":
        return Done(env.render_png(job.task_id, job.action, None if job.action is None else space, tool=job.tool))
    return Done(env.render_gif(job.task_id, job.action or (), space, tool=job.tool), rollouts=1)


def _reward(job: RewardJob) -> Done | ItemError:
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

    state = _state()
    reasoning = state.parsed.pop(id(job), None) or parse(job.completion, job.config)
    rollouts = hits = 0
    outcome = job.outcome
    if outcome is None:
        env = sim.get(job.env)
        if reasoning.action_error is not None:  # nothing to run: the gate is 0 whatever p says
            outcome = build_outcome(env.scene(job.task_id), None, None)
        else:
            outcome, hit = _outcome(env, job.task_id, reasoning.action, "pixel", job.tool)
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


def _dqn(job: DqnJob) -> Done | ItemError:
    import sim

    sim.get(job.env).scene(job.task_id)  # unknown task ids raise UnknownTaskError
    p = _state().gate.p_success(job.expert, job.task_id, job.actions, job.action_space)
    p = np.clip(np.nan_to_num(p, nan=0.0), 0.0, 1.0)
    value: dict[str, Any] = {
        "env": job.env,
        "task_id": job.task_id,
        "action_space": job.action_space,
        "expert": job.expert.name,
        "expert_split": job.expert.split,
        "p_success": p.tolist(),
    }
    if job.top_k is not None:
        order = np.argsort(-p, kind="stable")[: job.top_k]
        value["top_k"] = [
            {"index": int(i), "action": job.actions[int(i)].tolist(), "p_success": float(p[int(i)])}
            for i in order
        ]
    return Done(value)


def _feedback(job: Any) -> Done | ItemError:
    from service.work.feedback import run_feedback  # it builds on this module's score_job

    return run_feedback(job)


_HANDLERS = {"simulate": _simulate, "render": _render, "reward": _reward, "dqn": _dqn, "feedback": _feedback,
             "craft_reward": run_craft_reward}
