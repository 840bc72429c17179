"""The action cache: one shared set of in-scene actions, simulated on every task, stored as status shards.

Like PHYRE's `simulation_cache.py`, the candidate actions are one fixed set (uniform in [0, 1]^3,
kept only when the ball lies inside the scene) shared by all tasks. The cache is a status matrix
tasks x actions, written as shards of `TASKS_PER_SHARD` tasks x `ACTIONS_PER_BLOCK` actions so that a
killed run resumes where it stopped. Shards are filled action block by action block (all tasks get
block 0 before any gets block 1), so a partial cache is still even over tasks.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from functools import cache
from typing import Any
from pathlib import Path

import numpy as np
from tqdm import tqdm

from expert.engine import EngineMismatch, check_same, engine_tag, require_engine
from sim.phyre.actions import map_normalized
from sim.phyre.rollout import run, run_many
from sim.phyre.tasks import all_task_ids


def save_shard(path: Path, arrays: dict[str, np.ndarray], engine: str) -> None:
    """Write one shard's arrays and the engine that made them, atomically (a reader never sees half)."""
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez(tmp, **arrays, engine=np.array(engine))
    os.replace(tmp, path)

ACTION_SET_SEED = 0  # seed of the shared action set (like PHYRE's cache, one fixed set for all tasks)
ACTION_SET_SIZE = 10_000  # PHYRE's eval ranks 10,000 cached actions (`agents/neural_agent.py` rank_size)
ACTIONS_PER_BLOCK = 128  # columns per shard
TASKS_PER_SHARD = 25  # rows per shard (one shard = 3,200 rollouts, ~10-20 s on one core)
TEMPLATE_SIZE = 100  # tasks per template (PHYRE.md "Getting the official tasks")
DEFAULT_CACHE_DIR = Path("runs/expert-cache")  # git-ignored (`/runs/` in .gitignore)
FORMAT_VERSION = 2  # 2: meta.json and every targeted/near shard record the engine (`expert.engine`)

# Status codes of the matrix (PHYRE's SimulationStatus: NOT_SOLVED -1, INVALID_INPUT 0, SOLVED 1,
# `phyre/action_simulator.py:44-51`); UNKNOWN marks a pair not simulated yet.
SOLVED = 1
NOT_SOLVED = -1
INVALID = 0
UNKNOWN = -2


@cache
def action_set(size: int = ACTION_SET_SIZE, seed: int = ACTION_SET_SEED) -> np.ndarray:
    """The shared candidate actions (size x 3, float64, PHYRE-normalised), all inside the scene."""
    rng = np.random.default_rng(seed)
    kept: list[np.ndarray] = []
    count = 0
    while count < size:
        draw = rng.uniform(size=(size, 3))
        ok = np.array([map_normalized(a).invalid_reason is None for a in draw])
        kept.append(draw[ok])
        count += int(ok.sum())
    actions = np.concatenate(kept)[:size]
    actions.setflags(write=False)
    return actions


def status_of(task_id: str, action: Sequence[float]) -> int:
    """One rollout's status code (SOLVED, NOT_SOLVED or INVALID), via `sim.phyre.rollout.run`."""
    rollout = run(task_id, action, "normalized")
    if rollout.invalid_reason is not None or rollout.trace is None:
        return INVALID
    return SOLVED if rollout.trace.solved else NOT_SOLVED


def statuses_of(task_id: str, actions: Sequence[Sequence[float]]) -> np.ndarray:
    """`status_of` for many actions of one task (int8), in one call into the simulator."""
    return np.array([
        INVALID if r.invalid_reason is not None or r.trace is None else SOLVED if r.trace.solved else NOT_SOLVED
        for r in run_many(task_id, actions, "normalized")
    ], dtype=np.int8)


def simulate_block(task_ids: Sequence[str], actions: np.ndarray) -> np.ndarray:
    """Status codes (len(task_ids) x len(actions), int8) of every pair; module-level for workers."""
    out = np.empty((len(task_ids), len(actions)), dtype=np.int8)
    for i, task_id in enumerate(task_ids):
        out[i] = statuses_of(task_id, actions)
    return out


@dataclass(frozen=True, slots=True)
class ShardKey:
    """One shard: a block of tasks x a block of actions."""

    task_block: int
    action_block: int
    tasks_per_shard: int = TASKS_PER_SHARD
    actions_per_block: int = ACTIONS_PER_BLOCK

    @property
    def name(self) -> str:
        """File name of the shard."""
        return f"a{self.action_block:03d}-t{self.task_block:03d}.npy"


@dataclass(frozen=True, slots=True)
class CacheStatuses:
    """A loaded cache: task ids, the action set, statuses (tasks x actions, UNKNOWN where missing)."""

    task_ids: tuple[str, ...]
    actions: np.ndarray
    statuses: np.ndarray

    def rows(self, task_ids: Sequence[str]) -> np.ndarray:
        """Row indices of `task_ids`."""
        index = {t: i for i, t in enumerate(self.task_ids)}
        return np.array([index[t] for t in task_ids], dtype=np.int64)

    def simulated_columns(self) -> int:
        """How many leading actions are simulated on every task."""
        full = (self.statuses != UNKNOWN).all(axis=0)
        return int(np.argmin(full)) if not full.all() else int(full.size)


def _meta(actions_per_task: int, tasks_per_shard: int, actions_per_block: int, engine: dict) -> dict:
    return {
        "format_version": FORMAT_VERSION,
        "engine": engine,
        "action_set_seed": ACTION_SET_SEED,
        "action_set_size": ACTION_SET_SIZE,
        "actions_per_block": actions_per_block,
        "tasks_per_shard": tasks_per_shard,
        "actions_per_task": actions_per_task,
        "statuses": {"SOLVED": SOLVED, "NOT_SOLVED": NOT_SOLVED, "INVALID": INVALID, "UNKNOWN": UNKNOWN},
    }


def _save_atomic(path: Path, array: np.ndarray) -> None:
    tmp = path.with_suffix(".tmp.npy")
    np.save(tmp, array)
    os.replace(tmp, path)


def shard_keys(actions_per_task: int, tasks_per_shard: int = TASKS_PER_SHARD,
               actions_per_block: int = ACTIONS_PER_BLOCK) -> list[ShardKey]:
    """Every shard of a cache, in fill order (action block major)."""
    n_tasks = len(all_task_ids())
    blocks = -(-actions_per_task // actions_per_block)
    task_blocks = -(-n_tasks // tasks_per_shard)
    per_template = max(1, TEMPLATE_SIZE // tasks_per_shard)
    # Strided over templates: the first quarter of every template, then the second, ... so that a
    # partly filled action block still covers all 25 templates.
    order = sorted(range(task_blocks), key=lambda t: (t % per_template, t))
    return [ShardKey(t, a, tasks_per_shard, actions_per_block) for a in range(blocks) for t in order]


def pending_shards(cache_dir: Path, actions_per_task: int, tasks_per_shard: int = TASKS_PER_SHARD,
                   actions_per_block: int = ACTIONS_PER_BLOCK, max_shards: int | None = None) -> list[ShardKey]:
    """Shards not on disk yet among the first `max_shards` (default all), in fill order."""
    keys = shard_keys(actions_per_task, tasks_per_shard, actions_per_block)[:max_shards]
    return [k for k in keys if not (cache_dir / k.name).exists()]


def shard_inputs(key: ShardKey) -> tuple[tuple[str, ...], np.ndarray]:
    """The task ids and actions of a shard."""
    t, a = key.tasks_per_shard, key.actions_per_block
    return all_task_ids()[key.task_block * t:(key.task_block + 1) * t], action_set()[key.action_block * a:(key.action_block + 1) * a]


def claim(cache_dir: Path, engine: str | None = None) -> dict:
    """Check that new shards may go into `cache_dir` with the engine running now, and return the meta.

    `engine` names the engine asked for (default "native"; the pybox2d fallback only when named).
    Raises `EngineMismatch` when the engine is another, or the folder holds another engine's data
    (or data of unrecorded origin).
    """
    identity = require_engine(engine)
    cache_dir.mkdir(parents=True, exist_ok=True)
    meta_path = cache_dir / "meta.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if "engine" not in old:
            raise EngineMismatch(f"{cache_dir} holds shards of unrecorded engine (format {old.get('format_version')}); "
                                 "use a new folder")
        check_same(old["engine"], str(cache_dir))
        return old
    if any(cache_dir.glob("*.np[yz]")):
        raise EngineMismatch(f"{cache_dir} holds shards but no meta.json: their engine is unknown; use a new folder")
    meta = _meta(0, TASKS_PER_SHARD, ACTIONS_PER_BLOCK, identity)
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    return meta


def build(cache_dir: Path = DEFAULT_CACHE_DIR, actions_per_task: int = 256, jobs: int = 2,
          max_shards: int | None = None, progress: bool = True, tasks_per_shard: int = TASKS_PER_SHARD,
          actions_per_block: int = ACTIONS_PER_BLOCK, executor: Executor | None = None,
          engine: str | None = None) -> int:
    """Simulate the missing shards of a cache of `actions_per_task` actions on all tasks.

    Resumable: finished shards are on disk (written atomically) and are skipped. Returns the
    number of shards written by this call. `max_shards` limits the cache to the first shards of
    the fill order (for tests and partial caches). `executor` runs the shards (default: `jobs`
    local processes; `service.pool.ray_cluster.RayExecutor` runs them on a Ray cluster), `jobs` at a time.
    `engine`: see `claim` (the cache records its engine and never mixes two).
    """
    if actions_per_task > ACTION_SET_SIZE:
        raise ValueError(f"actions_per_task must be <= {ACTION_SET_SIZE}")
    meta_path = cache_dir / "meta.json"
    fresh = not meta_path.exists()
    old = claim(cache_dir, engine)
    if not fresh and (old["tasks_per_shard"], old["actions_per_block"]) != (tasks_per_shard, actions_per_block):
        raise ValueError(f"{cache_dir} was built with other shard sizes: {old}")
    actions_per_task = max(actions_per_task, old.get("actions_per_task", 0) if not fresh else 0)
    meta_path.write_text(json.dumps(_meta(actions_per_task, tasks_per_shard, actions_per_block, old["engine"]),
                                    indent=2) + "\n")
    np.save(cache_dir / "actions.npy", action_set())
    todo = pending_shards(cache_dir, actions_per_task, tasks_per_shard, actions_per_block, max_shards)
    bar = tqdm(total=len(todo) * tasks_per_shard * actions_per_block, unit="rollout", disable=not progress,
               desc="expert cache", smoothing=0.05)

    def save(key: ShardKey, block: np.ndarray) -> None:
        _save_atomic(cache_dir / key.name, block)
        bar.update(block.size)

    with executor or ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        written = run_shards(pool, todo, lambda key: pool.submit(simulate_block, *shard_inputs(key)), save, jobs)
    bar.close()
    return written


def run_shards(pool: Executor, todo: Iterable[Any], submit: Callable[[Any], Future | None],
               save: Callable[[Any, Any], None], jobs: int) -> int:
    """Submit each shard of `todo` (`submit` returns its future, or None to skip it), at most 2 x `jobs`
    in flight so the queue never holds every shard's inputs, and `save(shard, result)` each as it lands,
    in the order they finish. Returns the shards saved. Every cache builder (uniform, targeted, near)."""
    queue, running, written = list(todo), {}, 0
    while queue or running:
        while queue and len(running) < 2 * max(1, jobs):
            shard = queue.pop(0)
            future = submit(shard)
            if future is not None:
                running[future] = shard
        if not running:
            continue
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in done:
            save(running.pop(future), future.result())
            written += 1
    return written


def load(cache_dir: Path = DEFAULT_CACHE_DIR) -> CacheStatuses:
    """Every shard on disk as one matrix (tasks x ACTION_SET_SIZE), UNKNOWN where not simulated."""
    ids = all_task_ids()
    statuses = np.full((len(ids), ACTION_SET_SIZE), UNKNOWN, dtype=np.int8)
    meta_path = cache_dir / "meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    recorded = engine_tag(meta["engine"]) if "engine" in meta else None
    per_shard = meta.get("tasks_per_shard", TASKS_PER_SHARD)
    per_block = meta.get("actions_per_block", ACTIONS_PER_BLOCK)
    for path in sorted(cache_dir.glob("a*-t*.npy")):
        if ".tmp" in path.name:
            continue
        a_part, t_part = path.stem.split("-")
        a_block, t_block = int(a_part[1:]), int(t_part[1:])
        block = np.load(path)
        r0, c0 = t_block * per_shard, a_block * per_block
        statuses[r0:r0 + block.shape[0], c0:c0 + block.shape[1]] = block
    for path in sorted(cache_dir.glob("x*-t*.npz")):  # targeted shards (`expert.targeted`)
        if ".tmp" in path.name:
            continue
        data = np.load(path)
        same_engine(recorded, data, path)
        statuses[data["rows"], data["cols"]] = data["statuses"]
    extra = cache_dir / "extra.npz"
    if extra.exists():  # statuses filled in lazily by evaluation (see `expert.eval`)
        data = np.load(extra)
        statuses[data["rows"], data["cols"]] = data["statuses"]
    return CacheStatuses(ids, action_set(), statuses)


def same_engine(recorded: str | None, shard, path: Path) -> None:
    """Refuse a shard whose engine differs from its cache's (`meta.json`)."""
    tag = str(shard["engine"]) if "engine" in shard else None
    if tag != recorded:
        raise EngineMismatch(f"{path} was simulated by [{tag}], its cache by [{recorded}]: engines must not mix")


def save_extra(cache_dir: Path, rows: np.ndarray, cols: np.ndarray, values: np.ndarray) -> None:
    """Add lazily simulated (row, col, status) entries to the cache (merged with earlier ones).

    They are simulated now, so the engine running now must be the cache's.
    """
    meta_path = cache_dir / "meta.json"
    check_same(json.loads(meta_path.read_text()).get("engine") if meta_path.exists() else None, str(cache_dir))
    extra = cache_dir / "extra.npz"
    if extra.exists():
        old = np.load(extra)
        rows = np.concatenate([old["rows"], rows])
        cols = np.concatenate([old["cols"], cols])
        values = np.concatenate([old["statuses"], values])
    tmp = cache_dir / "extra.tmp.npz"
    np.savez(tmp, rows=rows.astype(np.int32), cols=cols.astype(np.int32), statuses=values.astype(np.int8))
    os.replace(tmp, extra)
