"""Remembered rollouts: a learned p sharpened near solutions by the training rollouts around the action.

A network that must score 10,000 actions in milliseconds is smooth at the scale of a few pixels,
and there PHYRE's outcome flips. The training data has the answer: for a task it trained on, the
cache holds rollouts next to the action (dense near every solving region, `expert.near`). The
memory keeps those rollouts (actions and outcomes) and refines the network's p as a Beta posterior,
the rule of the hybrid expert with remembered rollouts in place of fresh ones:

    p = (c * p_net + sum_j w_j y_j) / (c + sum_j w_j),   w_j = exp(-sum_k (a_k - a_jk)^2 / (2 h_k^2))

with one bandwidth h_k per action axis (x, y, r) and one prior weight c per task. A solving region
is often long along one axis and sharp along another (where the ball drops decides; how high it
starts hardly does), so the kernel is anisotropic: narrow across the boundary, wide along it, and
a few hundred rollouts cover the region. Far from every remembered action (beyond CUTOFF in the
scaled distance) the weights are 0 and p is the network's; a task never trained on has no memory.
Each task's (h_x, h_y, h_r, c) is fitted on its own remembered rollouts (each scored from the
others: leave-one-out) by log-loss, coordinate by coordinate over a grid; a task with too few
rollouts for that takes the median of the others. No simulator call at scoring time.

Lookup: per task, the set of grid cells (side = the cutoff, in scaled units) within one cell of a
remembered action; only queries in those cells can have a non-zero weight, and only they meet the
kernel.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from contextlib import suppress
from dataclasses import dataclass, field

import numpy as np
import torch

QUANT = 65_535  # actions stored as uint16 in units of 1/QUANT (1.5e-5: far finer than any bandwidth)
RADIUS = 0.15  # uniform / targeted rollouts kept when this close (normalised units) to a solving action
CUTOFF = 4.0  # weights beyond CUTOFF scaled units are taken as 0 (e^-8)
CHUNK = 2048  # query rows per pass (bounds the A x M weight matrix)
MIN_OWN = 32  # a task with fewer remembered rollouts takes the median parameters of the others
AXIS_GRID = (0.001, 0.002, 0.004, 0.008, 0.016, 0.032, 0.064, 0.128, 0.256, 0.512)  # per-axis bandwidths tried
PRIORS = (0.06, 0.12, 0.25, 0.5, 1.0, 2.0, 4.0)
START = (0.008, 0.008, 0.016)  # where the coordinate search starts (h_x, h_y, h_r)
SWEEPS = 2
_OFFSETS = np.array(list(itertools.product((-1, 0, 1), repeat=3)), dtype=np.int64)
_SPAN = 1 << 20  # cell coordinates packed into one int64 key


@dataclass(frozen=True, slots=True)
class Memory:
    """Per task i a block of remembered rollouts `starts[i]:starts[i+1]` of `actions` / `solved`, with
    its kernel: `bandwidths[i]` (h_x, h_y, h_r) and prior weight `priors[i]`."""

    task_ids: tuple[str, ...]
    starts: np.ndarray  # len(task_ids) + 1, int64
    actions: np.ndarray  # M x 3 float32
    solved: np.ndarray  # M float32 (0 or 1)
    bandwidths: np.ndarray  # T x 3 float64
    priors: np.ndarray  # T float64
    # Lookups built on first use (task -> row; task -> cell keys), kept with the memory they describe.
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @staticmethod
    def isotropic(task_ids: tuple[str, ...], starts: np.ndarray, actions: np.ndarray, solved: np.ndarray, h: float,
                  prior: float, r_scale: float = 1.0) -> Memory:
        """Every task the same kernel: bandwidth h on x and y, h / r_scale on r."""
        t = len(task_ids)
        return Memory(tuple(task_ids), np.asarray(starts, np.int64), np.asarray(actions, np.float32),
                      np.asarray(solved, np.float32), np.tile([h, h, h / r_scale], (t, 1)), np.full(t, float(prior)))

    def block(self, task_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
        """A task's remembered actions, outcomes, bandwidths (3) and prior (None when it has none)."""
        i = _index(self).get(task_id)
        if i is None or self.starts[i] == self.starts[i + 1]:
            return None
        s, e = self.starts[i], self.starts[i + 1]
        return self.actions[s:e], self.solved[s:e], self.bandwidths[i], float(self.priors[i])

    def refine(self, task_id: str, actions: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
        """p (A) of actions (A x 3, float32) refined by the task's remembered rollouts (same p if none).

        Only queries in a cell next to a remembered action meet the kernel (the others have every
        weight 0); there it is elementwise per (action, rollout) pair with a row sum of fixed
        length, so each p depends on its own action alone, whatever else is in the call.
        """
        found = self.block(task_id)
        if found is None or not len(actions):
            return p
        mem, y, h, prior = found
        near = np.flatnonzero(np.isin(_pack(_cells(actions.numpy(), h)), _cell_keys(self, task_id, mem, h)))
        if not len(near):
            return p
        q, p_np = actions.numpy(), p.numpy()
        out = p_np.copy()
        for i in range(0, len(near), CHUNK):
            rows = near[i:i + CHUNK]
            out[rows] = posterior(q[rows], p_np[rows], mem, y, h, prior)
        return torch.from_numpy(out)

    def to_state(self) -> dict:
        """Checkpoint form: actions as uint16 steps of 1/QUANT (kept in int16 bits), outcomes as bits."""
        q = np.round(self.actions.astype(np.float64) * QUANT).astype(np.uint16)
        return {"task_ids": list(self.task_ids), "starts": torch.from_numpy(self.starts),
                "actions": torch.from_numpy(q.view(np.int16)),
                "solved_bits": torch.from_numpy(np.packbits(self.solved.astype(bool))),
                "bandwidths": torch.from_numpy(self.bandwidths.astype(np.float32)),
                "priors": torch.from_numpy(self.priors.astype(np.float32))}

    @staticmethod
    def from_state(state: dict) -> Memory:
        """Inverse of `to_state`; also reads the first form (int16 shifted by 2^15, a uint8 per outcome,
        one isotropic kernel with a radius weight)."""
        raw = state["actions"].numpy()
        ids, starts = tuple(state["task_ids"]), state["starts"].numpy().astype(np.int64)
        if "solved_bits" not in state:
            return Memory.isotropic(ids, starts, (raw.astype(np.float64) + 32_768) / QUANT,
                                    state["solved"].numpy(), float(state["bandwidth"]), float(state["prior"]),
                                    float(state["r_scale"]))
        solved = np.unpackbits(state["solved_bits"].numpy())[:len(raw)].astype(np.float32)
        return Memory(ids, starts, (raw.view(np.uint16).astype(np.float64) / QUANT).astype(np.float32), solved,
                      state["bandwidths"].numpy().astype(np.float64), state["priors"].numpy().astype(np.float64))


_CELLS_KEPT = 512  # tasks whose cell keys a memory keeps at once


def _index(memory: Memory) -> dict[str, int]:
    if "index" not in memory._cache:
        memory._cache["index"] = {t: i for i, t in enumerate(memory.task_ids)}
    return memory._cache["index"]


def _cells(actions: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Grid cells of actions in the kernel's scaled space (side a hair over the cutoff)."""
    return np.floor(np.asarray(actions, np.float64) / (np.asarray(h, np.float64) * CUTOFF * 1.001)).astype(np.int64)


def _pack(cells: np.ndarray) -> np.ndarray:
    cells = cells + 2
    return (cells[..., 0] * _SPAN + cells[..., 1]) * _SPAN + cells[..., 2]


def _cell_keys(memory: Memory, task_id: str, mem: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Packed cells within one cell of a remembered action: a query closer than the cutoff to one lies in them."""
    cells = memory._cache.setdefault("cells", OrderedDict())
    keys = cells.get(task_id)
    if keys is None:  # oldest first out; a race between threads costs a recomputation, never a wrong key
        keys = np.unique(_pack(_cells(mem, h)[:, None] + _OFFSETS[None]))
        cells[task_id] = keys
        with suppress(KeyError):
            while len(cells) > _CELLS_KEPT:
                cells.popitem(last=False)
    return keys


def posterior(actions: np.ndarray, p: np.ndarray, mem: np.ndarray, y: np.ndarray, h: np.ndarray,
              prior: float) -> np.ndarray:
    """The Beta-posterior rule of the module docstring for A queries against M remembered rollouts (float32;
    each row's sums run over the M rollouts in one fixed order, so a row's value is the same in any batch)."""
    h = np.asarray(h, np.float32)
    u, v = np.asarray(actions, np.float32) / h, np.asarray(mem, np.float32) / h
    d2 = np.square(u[:, None, 0] - v[None, :, 0])
    d2 += np.square(u[:, None, 1] - v[None, :, 1])
    d2 += np.square(u[:, None, 2] - v[None, :, 2])
    d2 *= np.float32(-0.5)
    w = np.exp(d2)
    w[d2 <= -CUTOFF ** 2 / 2] = 0.0
    prior = np.float32(prior)
    return (prior * p + (w * y).sum(1)) / (prior + w.sum(1))


def select(actions: np.ndarray, statuses: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Which rollouts of one task to remember: all near-solution ones, and the others within RADIUS of
    a solving action (far ones never reach a query's weights). `statuses` 1 solved, -1 not, 0 INVALID."""
    valid = statuses != 0
    solving = actions[statuses == 1]
    if not len(solving):
        return np.zeros(len(actions), bool)
    close = np.sqrt(((actions[:, None] - solving[None]) ** 2).sum(-1)).min(1) < RADIUS
    return valid & (near | close)


def loo_losses(sq: np.ndarray, y: np.ndarray, p: np.ndarray, h: tuple[float, float, float]) -> np.ndarray:
    """Leave-one-out log-loss sum of one task's rollouts for each of PRIORS, at bandwidths h.
    `sq`: 3 x M x M squared differences per axis (float32)."""
    d2 = sq[0] * np.float32(-0.5 / h[0] ** 2)
    d2 += sq[1] * np.float32(-0.5 / h[1] ** 2)
    d2 += sq[2] * np.float32(-0.5 / h[2] ** 2)
    w = np.exp(d2)
    w[d2 <= -CUTOFF ** 2 / 2] = 0.0
    np.fill_diagonal(w, 0.0)
    s1, s0 = w @ y, w.sum(1)
    out = np.zeros(len(PRIORS))
    for j, c in enumerate(PRIORS):
        q = np.clip((c * p + s1) / (c + s0), 1e-6, 1 - 1e-6)
        out[j] = -float((y * np.log(q) + (1 - y) * np.log(1 - q)).sum())
    return out


def fit_task(actions: np.ndarray, y: np.ndarray, p: np.ndarray) -> tuple[tuple[float, float, float], float, float]:
    """A task's (h_x, h_y, h_r), prior and least leave-one-out log-loss sum: coordinate search from START
    over AXIS_GRID, SWEEPS times over the three axes, the best prior at every point."""
    a = np.asarray(actions, np.float32)
    sq = np.stack([np.square(a[:, None, k] - a[None, :, k]) for k in range(3)])
    y, p = np.asarray(y, np.float32), np.clip(p, 1e-6, 1 - 1e-6).astype(np.float32)
    h = list(START)
    seen: dict[tuple, np.ndarray] = {}

    def loss(point: tuple) -> np.ndarray:
        if point not in seen:
            seen[point] = loo_losses(sq, y, p, point)
        return seen[point]

    for _ in range(SWEEPS):
        for k in range(3):
            h[k] = min(AXIS_GRID, key=lambda v: loss(tuple(h[:k] + [v] + h[k + 1:])).min())
    best = loss(tuple(h))
    return (h[0], h[1], h[2]), PRIORS[int(best.argmin())], float(best.min())


def build(task_ids: tuple[str, ...], per_task: list[tuple[np.ndarray, np.ndarray]], p_net: list[np.ndarray]) -> tuple:
    """A Memory from each task's remembered (actions, solved) and the network's p at those actions, each
    task's kernel fitted by `fit_task`. Returns (memory, fit report)."""
    n = sum(len(y) for _, y in per_task)
    fits = [fit_task(a, y, p) if len(y) >= MIN_OWN else None for (a, y), p in zip(per_task, p_net, strict=True)]
    done = [f for f in fits if f is not None]
    common = ((tuple(float(v) for v in np.exp(np.median(np.log([f[0] for f in done]), 0))),
               float(np.median([f[1] for f in done]))) if done else (START, 1.0))
    bandwidths = np.array([f[0] if f else common[0] for f in fits], np.float64).reshape(-1, 3)
    priors = np.array([f[1] if f else common[1] for f in fits], np.float64)
    fitted = sum(f[2] for f in done)
    n_fitted = sum(len(y) for (_, y), f in zip(per_task, fits, strict=True) if f is not None)
    net_loss = 0.0
    for (_, y), p in zip(per_task, p_net, strict=True):
        pc = np.clip(p, 1e-6, 1 - 1e-6)
        net_loss -= float((y * np.log(pc) + (1 - y) * np.log(1 - pc)).sum())
    starts = np.cumsum([0] + [len(a) for a, _ in per_task]).astype(np.int64)
    actions = np.concatenate([a for a, _ in per_task]).astype(np.float32) if n else np.zeros((0, 3), np.float32)
    solved = np.concatenate([y for _, y in per_task]).astype(np.float32) if n else np.zeros(0, np.float32)
    memory = Memory(tuple(task_ids), starts, actions, solved, bandwidths, priors)
    # Quantise as the checkpoint will, so the memory in use is the one shipped.
    memory = Memory.from_state(memory.to_state())
    med = np.median(bandwidths, 0) if len(bandwidths) else np.array(START)
    return memory, {"rollouts": n, "tasks": len(per_task), "tasks_fitted": len(done),
                    "median_bandwidths": [round(float(v), 4) for v in med],
                    "median_prior": float(np.median(priors)) if len(priors) else None,
                    "loo_logloss_fitted": round(fitted / max(n_fitted, 1), 5), "net_logloss": round(net_loss / max(n, 1), 5)}


def from_cache(expert, split: str, cache_dir) -> tuple[Memory, dict]:
    """The memory of a split's training tasks from a cache (shared-set shards and `expert.near` shards);
    `expert` (a stacked expert without memory) gives the network's p."""
    from expert.cache import load
    from expert.near import load_near
    from expert.train import split_sides

    statuses, near = load(cache_dir), load_near(cache_dir)
    train_ids = tuple(split_sides(split)[0])
    per_task, p_net, kept = [], [], []
    order = np.argsort(near.rows, kind="stable")
    bounds = np.searchsorted(near.rows[order], np.arange(len(statuses.task_ids) + 1))
    for task_id, row in zip(train_ids, statuses.rows(train_ids), strict=True):
        known = statuses.statuses[row] != -2
        m = order[bounds[row]:bounds[row + 1]]
        actions = np.concatenate([statuses.actions[known], near.actions[m]])
        codes = np.concatenate([statuses.statuses[row][known], near.statuses[m]]).astype(np.int8)
        keep = select(actions, codes, np.r_[np.zeros(int(known.sum()), bool), np.ones(len(m), bool)])
        if not keep.any():
            continue
        kept.append(task_id)
        per_task.append((actions[keep], (codes[keep] == 1).astype(np.float32)))
        p_net.append(expert.p_success(task_id, actions[keep]))
    memory, report = build(tuple(kept), per_task, p_net)
    return memory, {**report, "split": split, "cache": str(cache_dir), "near_rollouts": int(len(near.rows))}
