"""Targeted cache entries: actions of the shared set drawn where a proposal model puts the answers.

Uniform samples find about one solving action in 80; a trained expert ranks actions well enough
that drawing from q(a) ∝ p(a) (over the first `candidates` actions of the shared set) finds solving
and near-solving actions many times more often. Each task gets `per_task` such draws (Gumbel top-k,
without replacement, from columns no uniform block uses), simulated like the uniform cache, and
written as shards `x{round}-t{task block}.npz` (rows, cols, statuses, q) beside the uniform shards,
atomically, so a killed run resumes. `expert.cache.load` merges them into the status matrix; the
proposal probability q of every draw is kept, so estimates under the uniform distribution can be
reweighted. Which actions get simulated never depends on their own outcome.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from expert.cache import (DEFAULT_CACHE_DIR, TASKS_PER_SHARD, action_set, claim, run_shards, save_shard,
                          simulate_block)
from expert.engine import engine_tag
from expert.validity import valid_mask
from sim.phyre.tasks import all_task_ids, load_scene

FIRST_TARGET_COLUMN = 1024  # targeted draws never take the first 1,024 columns (uniform blocks 0-7)
TEMPERATURE = 1.0  # q ∝ p ** (1 / TEMPERATURE)


def shard_path(cache_dir: Path, round_: int, task_block: int) -> Path:
    """File of one targeted shard."""
    return cache_dir / f"x{round_:02d}-t{task_block:03d}.npz"


def proposal(expert, task_id: str, candidates: int, known: np.ndarray | None = None,
             away: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Columns (>= FIRST_TARGET_COLUMN, valid in the task) and their proposal probabilities q; with
    `away` > 0, only columns farther than `away` from every `known` solving action (k x 3) of the task,
    so the draws look for solving regions the cache has not found yet."""
    cols = np.arange(FIRST_TARGET_COLUMN, candidates)
    actions = action_set()[cols]
    ok = valid_mask(load_scene(task_id), actions)
    if away > 0 and known is not None and len(known):
        ok &= np.sqrt(((actions[:, None] - known[None]) ** 2).sum(-1)).min(1) > away
    cols = cols[ok]
    p = expert.p_success(task_id, actions[ok])
    w = np.maximum(p, 1e-6) ** (1.0 / TEMPERATURE)
    return cols, w / max(w.sum(), 1e-300)


def draw(cols: np.ndarray, q: np.ndarray, k: int, seed: int) -> np.ndarray:
    """k distinct indices into `cols` drawn with probabilities q (Gumbel top-k)."""
    rng = np.random.default_rng(seed)
    keys = np.log(q) + rng.gumbel(size=q.size)
    return np.argsort(-keys)[:min(k, q.size)]


def _shard(task_ids: tuple[str, ...], rows: np.ndarray, weights: str, per_task: int, candidates: int,
           round_: int, known: list[np.ndarray | None] | None = None, away: float = 0.0) -> dict:
    from expert.weights import load_path

    torch.set_num_threads(1)
    expert = load_path(Path(weights))
    out_rows, out_cols, out_status, out_q = [], [], [], []
    for i, (task_id, row) in enumerate(zip(task_ids, rows, strict=True)):
        cols, q = proposal(expert, task_id, candidates, None if known is None else known[i], away)
        pick = draw(cols, q, per_task, seed=int(row) * 100 + round_)
        statuses = simulate_block([task_id], action_set()[cols[pick]])[0]
        out_rows.append(np.full(len(pick), row))
        out_cols.append(cols[pick])
        out_status.append(statuses)
        out_q.append(q[pick])
    return {"rows": np.concatenate(out_rows).astype(np.int32), "cols": np.concatenate(out_cols).astype(np.int32),
            "statuses": np.concatenate(out_status).astype(np.int8), "q": np.concatenate(out_q)}


def build(weights: Path, cache_dir: Path = DEFAULT_CACHE_DIR, per_task: int = 32, candidates: int = 4096,
          jobs: int = 1, round_: int = 0, progress: bool = True, reverse: bool = False,
          engine: str | None = None, task_ids: tuple[str, ...] | None = None, away: float = 0.0) -> int:
    """Simulate the missing targeted shards of one round (proposal from checkpoint `weights`).

    `away` > 0: candidates within that distance of a solving action the cache holds when the round
    starts are left out (`proposal`); the cache's solving actions are found without any of this
    round's outcomes, so which action is simulated still never depends on its own outcome.
    `reverse` walks the shards from the other end, so a second process can fill the same round.
    `engine`: see `expert.cache.claim`. `task_ids`: only the shards holding these tasks, and only
    these tasks' rows (a cross split's training tasks, so that no test task is simulated).
    """
    tag = engine_tag(claim(cache_dir, engine)["engine"])
    keep = None if task_ids is None else set(task_ids)
    ids = all_task_ids()
    if away > 0:
        from expert.near import solving_actions

        known = solving_actions(cache_dir)
    blocks = -(-len(ids) // TASKS_PER_SHARD)
    per_template = 4  # strided like the uniform shards: a partial round covers every template
    order = sorted(range(blocks), key=lambda t: (t % per_template, t))
    todo = [b for b in (order[::-1] if reverse else order) if not shard_path(cache_dir, round_, b).exists()]
    bar = tqdm(total=len(todo), unit="shard", disable=not progress, desc="targeted cache")

    def submit(b: int) -> Any:
        if shard_path(cache_dir, round_, b).exists():  # done by a process filling the other way
            return None
        rows = np.arange(b * TASKS_PER_SHARD, min((b + 1) * TASKS_PER_SHARD, len(ids)))
        if keep is not None:
            rows = rows[[ids[r] in keep for r in rows]]
            if not len(rows):
                return None
        return pool.submit(_shard, tuple(ids[r] for r in rows), rows, str(weights), per_task, candidates,
                           round_, [known.get(int(r)) for r in rows] if away > 0 else None, away)

    def save(b: int, arrays: dict[str, np.ndarray]) -> None:
        save_shard(shard_path(cache_dir, round_, b), arrays, tag)
        bar.update(1)

    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        written = run_shards(pool, todo, submit, save, jobs)
    bar.close()
    return written
