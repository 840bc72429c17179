"""A worker's preloaded state: its envs' tasks, its expert gate, its outcome cache (one per process)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

from service.registry.experts import LEARNED
from service.work.gate import Gate
from service.work.jobs import WorkerSpec
from service.work.outcome_cache import OutcomeCache


@dataclass(eq=False)
class Preloaded:
    """What a worker keeps between items: its spec, its expert gate, its outcomes, the chunk's parsed completions."""

    spec: WorkerSpec
    gate: Gate
    outcomes: OutcomeCache
    parsed: dict[int, Any] = field(default_factory=dict)  # id(job) -> Reasoning, for the current chunk


_STATE: Preloaded | None = None  # this process's preloaded state (one per worker process)


def init_worker(spec: WorkerSpec) -> dict[str, Any]:
    """Preload a worker: tasks of every env in `spec.envs`, then the expert. Returns what loaded.

    Raises:
        sim.errors.UnknownEnvironmentError: an env in the spec does not exist.
    """
    global _STATE
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per worker: no torch thread pools
    os.environ.setdefault("MKL_NUM_THREADS", "1")
    import sim

    for name, options in spec.env_options:
        sim.configure(name, **dict(options))
    tasks = {}
    for name in spec.envs:
        env = sim.get(name)
        ids = env.task_ids()
        if ids:
            env.scene(ids[0])
        tasks[name] = len(ids)
    state = Preloaded(spec=spec, gate=Gate(spec.expert_split),
                      outcomes=OutcomeCache(spec.cache_size, spec.cache_bytes))
    _STATE = state
    return {"tasks": tasks, "expert": {LEARNED: state.gate.preload()}}


def worker_state() -> Preloaded:
    """This process's state (preloaded by `init_worker`)."""
    if _STATE is None:  # used in-process without a pool: preload lazily, nothing but PHYRE
        init_worker(WorkerSpec(envs=("phyre",)))
    assert _STATE is not None
    return _STATE


def outcome_of(env: Any, task_id: str, action: Any, action_space: str, tool: str | None) -> tuple[Any, bool]:
    """The outcome of an action, from this worker's cache when it ran before. Returns (outcome, hit)."""
    state = worker_state()
    key = (env.name, task_id, tuple(float(v) for v in action), action_space, tool)
    hit = state.outcomes.get(key)
    if hit is not None:
        return hit, True
    outcome = env.simulate(task_id, action, action_space, tool=tool)
    state.outcomes.put(key, outcome)
    return outcome, False

