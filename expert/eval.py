"""Evaluation: PHYRE's AUCCESS and the paper's Pass@k, ranking the cached candidate actions of each task.

Protocol (PHYRE `phyre/metrics.py`, PHYRE.md "AUCCESS"): the agent ranks a candidate set, attempts
are simulated in rank order, invalid attempts are dropped, at most 100 valid attempts per task;
s_k = fraction of tasks solved within k attempts; AUCCESS = sum_k w_k s_k / sum_k w_k with
w_k = log(k+1) - log(k), k = 1..100. Pass@k (paper, Sec. "Experiments") is s_k.

Candidates are the cache's simulated actions of each task (the first `columns` of the shared action
set), so evaluation needs no new rollouts: the outcome of every attempt is read from the cache.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from expert.cache import INVALID, SOLVED, UNKNOWN, CacheStatuses
from expert.model import ExpertNet

if TYPE_CHECKING:
    from expert.scorer import Expert

MAX_ATTEMPTS = 100  # MAX_TEST_ATTEMPTS, `phyre/metrics.py:42`
PASS_AT = (1, 3, 5)  # the paper's Pass@1/3/5 (Table "Results on Phyre test sets")
RANDOM_SEED = 0  # seed of the random-ranking baseline
RANDOM_REPEATS = 20  # random rankings averaged for the baseline
SCORE_BATCH = 8  # scenes encoded per forward pass during evaluation


@dataclass(frozen=True, slots=True)
class EvalResult:
    """AUCCESS and Pass@k on a set of tasks, with the number of tasks and candidates per task."""

    auccess: float
    pass_at: dict[int, float]
    tasks: int
    candidates: int

    def to_dict(self) -> dict:
        """JSON-friendly form (percent for AUCCESS like PHYRE's tables, fractions for Pass@k)."""
        return {"auccess": round(100 * self.auccess, 2),
                **{f"pass@{k}": round(v, 3) for k, v in self.pass_at.items()},
                "tasks": self.tasks, "candidates": self.candidates}


def solved_at(ordered_statuses: np.ndarray) -> int | None:
    """The attempt (1-based, valid attempts only) that first solves, or None within MAX_ATTEMPTS."""
    valid = ordered_statuses[(ordered_statuses != INVALID) & (ordered_statuses != UNKNOWN)][:MAX_ATTEMPTS]
    hits = np.flatnonzero(valid == SOLVED)
    return int(hits[0]) + 1 if hits.size else None


def auccess(attempts: Sequence[int | None]) -> float:
    """PHYRE's AUCCESS from the first-solving attempt of each task (`phyre/metrics.py:313-332`)."""
    ks = np.arange(1, MAX_ATTEMPTS + 1)
    weights = np.log(ks + 1) - np.log(ks)
    first = np.array([math.inf if a is None else a for a in attempts], dtype=np.float64)
    solved = (first[None, :] <= ks[:, None]).mean(axis=1)
    return float((weights * solved).sum() / weights.sum())


def pass_at(attempts: Sequence[int | None], k: int) -> float:
    """Fraction of tasks solved within k attempts."""
    return float(np.mean([a is not None and a <= k for a in attempts]))


def result_of(attempts: Sequence[int | None], candidates: int) -> EvalResult:
    """AUCCESS and Pass@k of a list of first-solving attempts."""
    return EvalResult(auccess(attempts), {k: pass_at(attempts, k) for k in PASS_AT}, len(attempts), candidates)


@torch.no_grad()
def model_scores(model: ExpertNet, observations: torch.Tensor, actions: torch.Tensor) -> np.ndarray:
    """Logits (tasks x candidates) of the same candidates on every scene (eval mode, no grad)."""
    model.eval()
    out = []
    for i in range(0, observations.shape[0], SCORE_BATCH):
        obs = observations[i:i + SCORE_BATCH]
        feats = model.encode(obs)
        out.append(model.score(feats, actions[None].expand(obs.shape[0], -1, -1)).numpy())
    return np.concatenate(out)


def evaluate_scores(scores: np.ndarray, statuses: np.ndarray) -> EvalResult:
    """Rank each row's candidates by score (ties: lower index first) and read attempts off `statuses`."""
    attempts = [solved_at(row_status[np.argsort(-row_score, kind="stable")])
                for row_score, row_status in zip(scores, statuses, strict=True)]
    return result_of(attempts, statuses.shape[1])


def evaluate_model(model: ExpertNet, observations: torch.Tensor, cache: CacheStatuses,
                   task_ids: Sequence[str], columns: int) -> EvalResult:
    """AUCCESS / Pass@k of the model on `task_ids`, ranking the first `columns` cached actions."""
    rows = cache.rows(task_ids)
    actions = torch.tensor(cache.actions[:columns], dtype=torch.float32)
    scores = model_scores(model, observations[rows], actions)
    return evaluate_scores(scores, cache.statuses[rows, :columns])


def evaluate_random(cache: CacheStatuses, task_ids: Sequence[str], columns: int) -> EvalResult:
    """The random-ranking baseline on the same candidates (mean of RANDOM_REPEATS rankings)."""
    rows = cache.rows(task_ids)
    statuses = cache.statuses[rows, :columns]
    rng = np.random.default_rng(RANDOM_SEED)
    results = [evaluate_scores(rng.uniform(size=statuses.shape), statuses) for _ in range(RANDOM_REPEATS)]
    return EvalResult(float(np.mean([r.auccess for r in results])),
                      {k: float(np.mean([r.pass_at[k] for r in results])) for k in PASS_AT}, len(rows), columns)


def evaluate_oracle(cache: CacheStatuses, task_ids: Sequence[str], columns: int) -> EvalResult:
    """The upper bound on the same candidates: a task counts as solved at attempt 1 if any candidate solves."""
    rows = cache.rows(task_ids)
    attempts = [1 if (row == SOLVED).any() else None for row in cache.statuses[rows, :columns]]
    return result_of(attempts, columns)


MC_AGREEMENT_SEED = 1  # seed of the held-out actions used to compare the MC expert with the model
MC_HELD_OUT_FROM = 5_000  # held-out actions come from the shared set's columns >= this (never trained on)


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman rank correlation with average ranks for ties."""
    def ranks(x: np.ndarray) -> np.ndarray:
        order = np.argsort(x, kind="stable")
        r = np.empty(len(x))
        r[order] = np.arange(len(x))
        for value in np.unique(x):  # average ranks of ties
            tie = x == value
            r[tie] = r[tie].mean()
        return r
    ra, rb = ranks(np.asarray(a, float)), ranks(np.asarray(b, float))
    if ra.std() == 0 or rb.std() == 0:
        return float("nan")
    return float(np.corrcoef(ra, rb)[0, 1])


def mc_agreement(expert: Expert, task_ids: Sequence[str], per_task: int, k: int) -> dict:
    """Rank correlation of the MC expert with `expert.p_success` on held-out actions, and MC's cost.

    Per task: the model's top action among the held-out columns plus `per_task - 1` random valid ones.
    """
    import time

    from expert.cache import action_set
    from expert.mc import mc_p_success
    from expert.validity import valid_mask
    from sim.phyre.tasks import load_scene

    rng = np.random.default_rng(MC_AGREEMENT_SEED)
    held_out = action_set()[MC_HELD_OUT_FROM:]
    p_model: list[float] = []
    p_mc: list[float] = []
    seconds = 0.0
    for task_id in task_ids:
        candidates = held_out[valid_mask(load_scene(task_id), held_out)]
        scores = expert.p_success(task_id, candidates)
        pick = [int(np.argmax(scores)), *rng.choice(len(candidates), per_task - 1, replace=False)]
        for i in pick:
            start = time.perf_counter()
            p_mc.append(mc_p_success(task_id, candidates[i], k=k))
            seconds += time.perf_counter() - start
            p_model.append(float(scores[i]))
    return {"pairs": len(p_mc), "k": k, "spearman": round(spearman(np.array(p_model), np.array(p_mc)), 3),
            "mc_positive_share": round(float(np.mean(np.array(p_mc) > 0)), 3),
            "mc_seconds_per_action": round(seconds / max(len(p_mc), 1), 4)}


def attempt_task(task_id: str, order: np.ndarray, known: np.ndarray) -> tuple[int | None, np.ndarray, np.ndarray]:
    """Walk a ranked list of action-set columns, simulating those not known yet (module-level for workers).

    `known` holds the cached status of each ranked column (UNKNOWN where not simulated). Returns the
    first solving attempt (valid attempts only, at most MAX_ATTEMPTS) and the newly simulated
    columns with their statuses.
    """
    from expert.cache import action_set, status_of

    actions = action_set()
    new_cols: list[int] = []
    new_statuses: list[int] = []
    attempts = 0
    for col, status in zip(order, known, strict=True):
        if status == UNKNOWN:
            status = status_of(task_id, actions[col])
            new_cols.append(int(col))
            new_statuses.append(int(status))
        if status == INVALID:
            continue
        attempts += 1
        if status == SOLVED:
            return attempts, np.array(new_cols, dtype=np.int64), np.array(new_statuses, dtype=np.int8)
        if attempts == MAX_ATTEMPTS:
            break
    return None, np.array(new_cols, dtype=np.int64), np.array(new_statuses, dtype=np.int8)


def evaluate_ranked(model: ExpertNet, observations: torch.Tensor, cache: CacheStatuses, task_ids: Sequence[str],
                    rank_size: int, jobs: int, cache_dir: Path | None = None, progress: bool = True) -> EvalResult:
    """AUCCESS / Pass@k ranking the first `rank_size` actions of the shared set (PHYRE ranks 10,000).

    Attempts not in the cache are simulated (in `jobs` processes) and, with `cache_dir`, added to it
    (`expert.cache.save_extra`) so that a rerun is free. Actions the simulator would reject as
    INVALID are dropped before ranking (`expert.validity`), as PHYRE drops invalid attempts.
    """
    from concurrent.futures import ProcessPoolExecutor

    from tqdm import tqdm

    from expert.cache import save_extra
    from expert.validity import valid_mask
    from sim.phyre.tasks import load_scene

    rows = cache.rows(task_ids)
    actions = cache.actions[:rank_size]
    scores = model_scores(model, observations[rows], torch.tensor(actions, dtype=torch.float32))
    jobs_in = []
    for task_id, row, row_scores in zip(task_ids, rows, scores, strict=True):
        cols = np.flatnonzero(valid_mask(load_scene(task_id), actions))
        order = cols[np.argsort(-row_scores[cols], kind="stable")]
        jobs_in.append((task_id, order, cache.statuses[row, order]))
    attempts: list[int | None] = []
    extra_rows, extra_cols, extra_statuses = [], [], []
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        results = pool.map(attempt_task, *zip(*jobs_in, strict=True), chunksize=4)
        for row, (first, cols, statuses) in tqdm(zip(rows, results, strict=True), total=len(rows),
                                                 desc="eval attempts", disable=not progress):
            attempts.append(first)
            extra_rows.append(np.full(len(cols), row))
            extra_cols.append(cols)
            extra_statuses.append(statuses)
    if cache_dir is not None and sum(len(c) for c in extra_cols):
        save_extra(cache_dir, np.concatenate(extra_rows), np.concatenate(extra_cols),
                   np.concatenate(extra_statuses))
    return result_of(attempts, rank_size)
