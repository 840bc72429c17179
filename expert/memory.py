"""Remembered rollouts: a learned p sharpened near solutions by the training rollouts around the action.

A network that must score 10,000 actions in milliseconds is smooth at the scale of a few pixels,
and there PHYRE's outcome flips. The training data has the answer: for a task it trained on, the
cache holds rollouts next to the action (dense near every solving region, `expert.near`). The
memory keeps those rollouts (actions and outcomes) and refines the network's p as a Beta posterior,
the rule of the hybrid expert with remembered rollouts in place of fresh ones:

    p = (prior * p_net + sum_j w_j y_j) / (prior + sum_j w_j),   w_j = exp(-|a - a_j|^2 / (2 h^2))

where |.| weights the radius axis by `r_scale`. Far from every remembered action the weights vanish
and p is the network's; a task never trained on has no memory. `h`, `prior` and `r_scale` are fitted
on the remembered rollouts themselves (each one scored from the others: leave-one-out), by log-loss.
No simulator call at scoring time.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import torch

QUANT = 65_535  # actions stored as uint16 in units of 1/QUANT (1.5e-5: far finer than any bandwidth)
RADIUS = 0.15  # uniform / targeted rollouts kept when this close (normalised units) to a solving action
CUTOFF = 4.0  # weights beyond CUTOFF bandwidths are taken as 0 (e^-8)
CHUNK = 2048  # query rows per pass (bounds the A x M weight matrix)
GRID = {"bandwidth": (0.004, 0.007, 0.01, 0.015, 0.02, 0.03), "prior": (0.5, 1.0, 2.0, 4.0, 8.0),
        "r_scale": (0.5, 1.0, 2.0)}


@dataclass(frozen=True, slots=True)
class Memory:
    """Per task a block of remembered rollouts: `starts[i]:starts[i+1]` of `actions` / `solved`."""

    task_ids: tuple[str, ...]
    starts: np.ndarray  # len(task_ids) + 1, int64
    actions: np.ndarray  # M x 3 float32
    solved: np.ndarray  # M float32 (0 or 1)
    bandwidth: float
    prior: float
    r_scale: float

    def block(self, task_id: str) -> tuple[np.ndarray, np.ndarray] | None:
        """The remembered actions and outcomes of a task (None when it has none)."""
        i = _index(self).get(task_id)
        if i is None or self.starts[i] == self.starts[i + 1]:
            return None
        s, e = self.starts[i], self.starts[i + 1]
        return self.actions[s:e], self.solved[s:e]

    def refine(self, task_id: str, actions: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
        """p (A) of actions (A x 3, float32) refined by the task's remembered rollouts (same p if none).

        Elementwise per (action, rollout) pair and a row sum of fixed length, so each p depends on
        its own action alone, whatever else is in the call.
        """
        found = self.block(task_id)
        if found is None:
            return p
        mem, y = (torch.from_numpy(v) for v in found)
        return torch.cat([posterior(actions[i:i + CHUNK], p[i:i + CHUNK], mem, y, self.bandwidth, self.prior,
                                    self.r_scale) for i in range(0, len(actions), CHUNK)]) if len(actions) else p

    def to_state(self) -> dict:
        """Checkpoint form (actions as int16 steps of 1/QUANT shifted by 2^15, uint8 outcomes)."""
        return {"task_ids": list(self.task_ids), "starts": torch.from_numpy(self.starts),
                "actions": torch.from_numpy((np.round(self.actions.astype(np.float64) * QUANT) - 32_768).astype(np.int16)),
                "solved": torch.from_numpy(self.solved.astype(np.uint8)),
                "bandwidth": self.bandwidth, "prior": self.prior, "r_scale": self.r_scale}

    @staticmethod
    def from_state(state: dict) -> Memory:
        """Inverse of `to_state`."""
        return Memory(tuple(state["task_ids"]), state["starts"].numpy().astype(np.int64),
                      ((state["actions"].numpy().astype(np.float64) + 32_768) / QUANT).astype(np.float32), state["solved"].numpy().astype(np.float32),
                      float(state["bandwidth"]), float(state["prior"]), float(state["r_scale"]))


_INDEX: dict[int, dict[str, int]] = {}


def _index(memory: Memory) -> dict[str, int]:
    key = id(memory.starts)
    if key not in _INDEX:
        _INDEX[key] = {t: i for i, t in enumerate(memory.task_ids)}
    return _INDEX[key]


def posterior(actions: torch.Tensor, p: torch.Tensor, mem: torch.Tensor, y: torch.Tensor, bandwidth: float,
              prior: float, r_scale: float, leave_out_self: bool = False) -> torch.Tensor:
    """The Beta-posterior rule of the module docstring for A queries against M remembered rollouts."""
    d2 = ((actions[:, None, 0] - mem[None, :, 0]) ** 2 + (actions[:, None, 1] - mem[None, :, 1]) ** 2
          + (r_scale * (actions[:, None, 2] - mem[None, :, 2])) ** 2) / (2 * bandwidth ** 2)
    w = torch.where(d2 < CUTOFF ** 2 / 2, torch.exp(-d2), torch.zeros(()))
    if leave_out_self:
        w.fill_diagonal_(0.0)
    return (prior * p + (w * y[None]).sum(1)) / (prior + w.sum(1))


def select(actions: np.ndarray, statuses: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Which rollouts of one task to remember: all near-solution ones, and the others within RADIUS of
    a solving action (far ones never reach a query's weights). `statuses` 1 solved, -1 not, 0 INVALID."""
    valid = statuses != 0
    solving = actions[statuses == 1]
    if not len(solving):
        return np.zeros(len(actions), bool)
    close = np.sqrt(((actions[:, None] - solving[None]) ** 2).sum(-1)).min(1) < RADIUS
    return valid & (near | close)


def build(task_ids: tuple[str, ...], per_task: list[tuple[np.ndarray, np.ndarray]], p_net: list[np.ndarray]) -> tuple:
    """A Memory from each task's remembered (actions, solved) and the network's p at those actions;
    the parameters are the GRID point of least leave-one-out log-loss. Returns (memory, fit report)."""
    tensors = [(torch.from_numpy(a.astype(np.float32)), torch.from_numpy(y.astype(np.float32)),
                torch.from_numpy(np.clip(p, 1e-6, 1 - 1e-6).astype(np.float32)))
               for (a, y), p in zip(per_task, p_net, strict=True) if len(a)]
    n = sum(len(y) for _, y, _ in tensors)
    points = list(itertools.product(GRID["bandwidth"], GRID["prior"], GRID["r_scale"]))
    loss = dict.fromkeys(points, 0.0)
    for a, y, p in tensors:  # one distance matrix per (task, r_scale), one weight matrix per bandwidth
        for r_scale in GRID["r_scale"]:
            d2 = ((a[:, None] - a[None]) ** 2 * torch.tensor([1.0, 1.0, r_scale ** 2])).sum(-1)
            for h in GRID["bandwidth"]:
                w = torch.where(d2 < (CUTOFF * h) ** 2, torch.exp(-d2 / (2 * h * h)), torch.zeros(()))
                w.fill_diagonal_(0.0)
                s1, s0 = (w * y[None]).sum(1), w.sum(1)
                for prior in GRID["prior"]:
                    q = ((prior * p + s1) / (prior + s0)).clamp(1e-6, 1 - 1e-6)
                    loss[(h, prior, r_scale)] -= float((y * q.log() + (1 - y) * (1 - q).log()).sum())
    h, prior, r_scale = min(points, key=loss.__getitem__)
    net_loss = -sum(float((y * p.log() + (1 - y) * (1 - p).log()).sum()) for _, y, p in tensors) / max(n, 1)
    starts = np.cumsum([0] + [len(a) for a, _ in per_task]).astype(np.int64)
    actions = np.concatenate([a for a, _ in per_task]).astype(np.float32) if n else np.zeros((0, 3), np.float32)
    solved = np.concatenate([y for _, y in per_task]).astype(np.float32) if n else np.zeros(0, np.float32)
    memory = Memory(tuple(task_ids), starts, actions, solved, h, prior, r_scale)
    # Quantise as the checkpoint will, so the memory in use is the one shipped.
    memory = Memory.from_state(memory.to_state())
    return memory, {"rollouts": n, "tasks": len(tensors), "bandwidth": h, "prior": prior, "r_scale": r_scale,
                    "loo_logloss": round(loss[(h, prior, r_scale)] / max(n, 1), 5), "net_logloss": round(net_loss, 5),
                    "grid": [{"bandwidth": k[0], "prior": k[1], "r_scale": k[2], "loo_logloss": round(v / max(n, 1), 5)}
                             for k, v in loss.items()]}


def from_cache(expert, split: str, cache_dir) -> tuple[Memory, dict]:
    """The memory of a split's training tasks from a cache (shared-set shards and `expert.near` shards);
    `expert` (a stacked expert without memory) gives the network's p."""
    from expert.cache import load
    from expert.near import load_near
    from expert.train import split_sides

    statuses, near = load(cache_dir), load_near(cache_dir)
    train_ids = tuple(split_sides(split)[0])
    per_task, p_net, kept = [], [], []
    for task_id, row in zip(train_ids, statuses.rows(train_ids), strict=True):
        known = statuses.statuses[row] != -2
        m = near.rows == row
        actions = np.concatenate([statuses.actions[known], near.actions[m]])
        codes = np.concatenate([statuses.statuses[row][known], near.statuses[m]]).astype(np.int8)
        keep = select(actions, codes, np.r_[np.zeros(int(known.sum()), bool), np.ones(int(m.sum()), bool)])
        if not keep.any():
            continue
        kept.append(task_id)
        per_task.append((actions[keep], (codes[keep] == 1).astype(np.float32)))
        p_net.append(expert.p_success(task_id, actions[keep]))
    memory, report = build(tuple(kept), per_task, p_net)
    return memory, {**report, "split": split, "cache": str(cache_dir), "near_rollouts": int(len(near.rows))}
