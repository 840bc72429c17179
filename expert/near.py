"""Near-solution cache entries: Gaussian perturbations of every task's known solving actions.

A policy in training puts its actions near solutions, and there PHYRE's outcome turns on a few
pixels; uniform samples almost never land there. For each task with solving actions in the cache
(uniform or targeted shards: found without looking at any perturbation's outcome), `per_task`
perturbations are drawn: a solving action chosen uniformly, a sigma chosen uniformly from `SIGMAS`,
independent N(0, sigma^2) noise on x, y, r, clipped to [0, 1]. Each is simulated like the rest of the
cache (INVALID kept as such) and written to shards `n{round}-t{task block}.npz` (rows, actions,
statuses, sigma, centre, engine), atomically, so a killed run resumes. The sampling density is
recorded (the centre and sigma of every draw), so estimates under another distribution can be
reweighted; which action is simulated never depends on its own outcome.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from expert.cache import (DEFAULT_CACHE_DIR, SOLVED, TASKS_PER_SHARD, UNKNOWN, claim, load, run_shards,
                          same_engine, save_shard, statuses_of)
from expert.engine import engine_tag
from sim.phyre.tasks import all_task_ids

SIGMAS = (0.01, 0.03, 0.05)  # the scales a policy's GRPO group spreads over (normalised units)
NEAR_SEED = 20_261_218  # seed family of the perturbations (apart from every held-out set's)
BALANCE_RADIUS = 0.1  # `balanced` rounds: solving actions closer than this count as one region


@dataclass(frozen=True, slots=True)
class NearPairs:
    """Every near-solution pair on disk: task rows, actions (N x 3), statuses (N), sigma and centre (N x 3)."""

    rows: np.ndarray
    actions: np.ndarray
    statuses: np.ndarray
    sigmas: np.ndarray
    centres: np.ndarray


def shard_path(cache_dir: Path, round_: int, task_block: int) -> Path:
    """File of one near-solution shard."""
    return cache_dir / f"n{round_:02d}-t{task_block:03d}.npz"


def region_weights(centres: np.ndarray, radius: float = BALANCE_RADIUS) -> np.ndarray:
    """Probabilities over `centres` inversely proportional to how many of them lie within `radius`: each
    solving region gets about the same share of draws, however densely earlier rounds sampled it."""
    crowd = (np.sqrt(((centres[:, None] - centres[None]) ** 2).sum(-1)) < radius).sum(1)
    return (1.0 / crowd) / (1.0 / crowd).sum()


def perturb(centres: np.ndarray, n: int, seed: tuple[int, ...], sigmas: tuple[float, ...] = SIGMAS,
            balanced: bool = False) -> tuple:
    """n perturbations of rows of `centres` (each drawn uniformly, or by `region_weights` when
    `balanced`): actions, sigmas, centres."""
    rng = np.random.default_rng(list(seed))
    which = (rng.choice(len(centres), size=n, p=region_weights(centres)) if balanced
             else rng.integers(len(centres), size=n))
    sigma = np.asarray(sigmas)[rng.integers(len(sigmas), size=n)]
    actions = np.clip(centres[which] + rng.normal(size=(n, 3)) * sigma[:, None], 0.0, 1.0)
    return actions, sigma, centres[which]


def _shard(task_ids: tuple[str, ...], rows: np.ndarray, centres: list[np.ndarray], per_task: int,
           round_: int, sigmas: tuple[float, ...] = SIGMAS, balanced: bool = False) -> dict:
    out: dict[str, list] = {"rows": [], "actions": [], "statuses": [], "sigma": [], "centre": []}
    for task_id, row, c in zip(task_ids, rows, centres, strict=True):
        actions, sigma, centre = perturb(c, per_task, (NEAR_SEED, round_, int(row)), sigmas, balanced)
        out["rows"].append(np.full(per_task, row, np.int32))
        out["actions"].append(actions)
        out["statuses"].append(statuses_of(task_id, actions))
        out["sigma"].append(sigma)
        out["centre"].append(centre)
    return {k: np.concatenate(v) for k, v in out.items()}


def solving_actions(cache_dir: Path, task_ids: tuple[str, ...] | None = None) -> dict[int, np.ndarray]:
    """Row -> the solving actions (k x 3) of the cache (shared-set and earlier near-solution shards alike),
    for tasks with any."""
    statuses, near = load(cache_dir), load_near(cache_dir)
    keep = None if task_ids is None else set(statuses.rows(task_ids).tolist())
    found = near.statuses == SOLVED
    out = {}
    for row in np.union1d(np.flatnonzero((statuses.statuses == SOLVED).any(1)), near.rows[found]):
        if keep is None or int(row) in keep:
            out[int(row)] = np.concatenate([statuses.actions[statuses.statuses[row] == SOLVED],
                                            near.actions[found & (near.rows == row)]])
    return out


def build(cache_dir: Path = DEFAULT_CACHE_DIR, per_task: int = 64, jobs: int = 1, round_: int = 0,
          progress: bool = True, engine: str | None = None, task_ids: tuple[str, ...] | None = None,
          sigmas: tuple[float, ...] = SIGMAS, balanced: bool = False) -> int:
    """Simulate the missing near-solution shards of one round; returns the shards written.

    Centres: the solving actions the cache holds when the round starts, earlier rounds' included
    (for `task_ids` only, if given). `sigmas`: the scales drawn from (recorded per draw). `balanced`:
    centres drawn by `region_weights`. `engine`: see `expert.cache.claim`.
    """
    tag = engine_tag(claim(cache_dir, engine)["engine"])
    ids = all_task_ids()
    centres = solving_actions(cache_dir, task_ids)
    blocks = sorted({r // TASKS_PER_SHARD for r in centres}, key=lambda b: (b % 4, b))
    todo = [b for b in blocks if not shard_path(cache_dir, round_, b).exists()]
    bar = tqdm(total=len(todo), unit="shard", disable=not progress, desc="near-solution cache")

    def submit(b: int) -> Any:
        rows = np.array([r for r in range(b * TASKS_PER_SHARD, (b + 1) * TASKS_PER_SHARD) if r in centres])
        return pool.submit(_shard, tuple(ids[r] for r in rows), rows, [centres[int(r)] for r in rows],
                           per_task, round_, tuple(sigmas), balanced)

    def save(b: int, arrays: dict[str, np.ndarray]) -> None:
        save_shard(shard_path(cache_dir, round_, b), arrays, tag)
        bar.update(1)

    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        written = run_shards(pool, todo, submit, save, jobs)
    bar.close()
    return written


def load_near(cache_dir: Path = DEFAULT_CACHE_DIR) -> NearPairs:
    """Every near-solution pair of a cache (empty arrays when there are none)."""
    import json

    meta = json.loads((cache_dir / "meta.json").read_text()) if (cache_dir / "meta.json").exists() else {}
    recorded = engine_tag(meta["engine"]) if "engine" in meta else None
    parts = []
    for path in sorted(cache_dir.glob("n*-t*.npz")):
        if ".tmp" in path.name:
            continue
        data = np.load(path)
        same_engine(recorded, data, path)
        parts.append({k: data[k] for k in ("rows", "actions", "statuses", "sigma", "centre")})
    if not parts:
        return NearPairs(np.zeros(0, np.int32), np.zeros((0, 3)), np.zeros(0, np.int8), np.zeros(0), np.zeros((0, 3)))
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    assert UNKNOWN not in cat["statuses"]
    return NearPairs(cat["rows"], cat["actions"], cat["statuses"], cat["sigma"], cat["centre"])
