"""How well every expert the service offers ranks actions of every kind a trainer produces; one JSON line.

Usage: python benchmarks/expert_quality.py [--quick] [--weights-dir expert/weights] [--mc-tasks 25]
       [--mc-per-kind 8] [--ceiling-k 64] [--unseen-tasks N] [--pass-every 0] [--auccess-tasks 0]
       [--diagram PNG] [--jobs 1]

Held-out sets (`expert.heldout`, fixed and versioned there; seeds apart from all training data):
`in-sample` (125 tasks every shipped `full` trained on) and `unseen` (125 tasks of Testing Set 1,
templates `cross1` never saw), each with the kinds `uniform`, `near-0.01/0.03/0.05` (perturbations
of solving actions found fresh) and `policy` (half near at sigma 0.03, half uniform). INVALID
actions are left out of every figure.

- `learned`: ROC AUC per kind, `pooled` (all kinds together) and `per_task` (mean AUC over tasks
  with both outcomes, all kinds together) of `full` on `in-sample` and of `cross1` on `unseen`, on
  every pair; `full_network` is `full` without its memory of training rollouts (`expert.memory`).
- `sample`: `--mc-tasks` tasks of `in-sample` x `--mc-per-kind` valid pairs per kind, on which every
  expert is scored: learned `full`, `mc` at K = 4 and 16 (sigma 0.02, the service's jitter), `hybrid`
  (learned p as a prior worth 2 rollouts + the first 4 of those copies, the service's default rule)
  and the chaos `ceiling`: the MC p of `--ceiling-k` copies jittered by 1e-4 (about 0.03 px), the
  best any smooth p can do against one rollout's 0/1. Pooled figures weight each kind as in the full
  set; `share` = AUC / the ceiling's AUC. `cost_ms`: CPU ms per completion (one action).
- `ece_mc`: calibration error of `full` against the MC p (K = 16) on the sample (kinds weighted as
  in the full set), 10 bins; `ece_label` against the outcomes of every in-sample pair.
- `pass@1` / `auccess` (optional): `crossN` ranks the first 10,000 actions of the shared set on the
  paper's Testing Set N (every `--pass-every`-th task), attempts simulated in rank order.
`--quick`: 20 tasks per set, a sample of 10 x 4, ceiling K 16 (a smoke run of a few minutes).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from expert import heldout  # noqa: E402
from expert.cache import DEFAULT_CACHE_DIR, SOLVED, UNKNOWN, action_set, load, statuses_of  # noqa: E402
from expert.engine import engine_tag  # noqa: E402
from expert.eval import auccess  # noqa: E402
from expert.mc import MC_SIGMA, jittered  # noqa: E402
from expert.stacked import StackedExpert  # noqa: E402
from expert.validity import valid_mask  # noqa: E402
from expert.weights import load_path  # noqa: E402
from sim.phyre.tasks import load_scene, split_task_ids  # noqa: E402

RANK_SIZE = 10_000
MAX_ATTEMPTS = 100
BINS = 10
HYBRID_PRIOR, HYBRID_K = 2.0, 4
CEILING_SIGMA = 1e-4
SEED = 20261214


def roc_auc(scores: np.ndarray, labels: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Area under the ROC curve (ties count half), optionally weighted; NaN without both classes."""
    w = np.ones(len(scores)) if weights is None else weights
    y = labels.astype(bool)
    if not y.any() or y.all():
        return float("nan")
    order = np.argsort(scores, kind="stable")
    s, y, w = scores[order], y[order], w[order]
    _, start = np.unique(s, return_index=True)
    neg_below = total = 0.0
    for g in np.split(np.arange(len(s)), start[1:]):
        wp, wn = w[g][y[g]].sum(), w[g][~y[g]].sum()
        total += wp * (neg_below + wn / 2)
        neg_below += wn
    return float(total / (w[y].sum() * w[~y].sum()))


def ece(p: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None) -> tuple[float, list]:
    """Expected calibration error over equal-width bins, and the bins (mean p, mean target, weight)."""
    w = np.ones(len(p)) if weights is None else weights
    idx = np.minimum((p * BINS).astype(int), BINS - 1)
    total, bins = 0.0, []
    for b in range(BINS):
        m = idx == b
        if w[m].sum() == 0:
            continue
        mp, mt = np.average(p[m], weights=w[m]), np.average(target[m], weights=w[m])
        total += w[m].sum() * abs(mp - mt)
        bins.append((float(mp), float(mt), float(w[m].sum() / w.sum())))
    return float(total / w.sum()), bins


def scores_of(expert, data: heldout.HeldOut) -> tuple[np.ndarray, float]:
    """p of every pair, task by task, and the CPU seconds it took."""
    ids = np.array(data.task_ids)
    out = np.zeros(len(ids))
    t0 = time.process_time()
    for t in dict.fromkeys(data.task_ids):
        m = ids == t
        out[m] = expert.p_success(t, data.actions[m])
    return out, time.process_time() - t0


def table(p: np.ndarray, data: heldout.HeldOut, weights: np.ndarray | None = None) -> dict:
    """AUC per kind, pooled and per-task mean (valid pairs only)."""
    w = np.ones(len(p)) if weights is None else weights
    v = data.valid
    out = {k: round(roc_auc(p[v & (data.kinds == k)], data.solved[v & (data.kinds == k)]), 4)
           for k in heldout.KINDS if (v & (data.kinds == k)).any()}
    out["pooled"] = round(roc_auc(p[v], data.solved[v], w[v]), 4)
    ids = np.array(data.task_ids)
    per = [roc_auc(p[v & (ids == t)], data.solved[v & (ids == t)]) for t in dict.fromkeys(data.task_ids)]
    out["per_task"] = round(float(np.nanmean(per)), 4) if np.isfinite(per).any() else float("nan")
    return out


def copies_solved(data: heldout.HeldOut, k: int, sigma: float, seed: int) -> tuple[np.ndarray, float]:
    """Solved flags (N x k) of jittered copies of every pair (INVALID copies fail), and CPU s per rollout."""
    out = np.zeros((len(data.solved), k), bool)
    t0, n = time.process_time(), 0
    ids = np.array(data.task_ids)
    for t in dict.fromkeys(data.task_ids):
        scene = load_scene(t)
        for i in np.flatnonzero(ids == t):
            c = jittered(data.actions[i], k, seed, sigma)
            ok = valid_mask(scene, c)
            out[i, ok] = statuses_of(t, c[ok]) == SOLVED
            n += int(ok.sum())
    return out, (time.process_time() - t0) / max(n, 1)


def sample(data: heldout.HeldOut, tasks: int, per_kind: int) -> tuple[heldout.HeldOut, np.ndarray]:
    """`per_kind` valid pairs per kind on every n-th of `tasks` tasks, and weights giving each kind its
    share of the full set's valid pairs."""
    rng = np.random.default_rng(SEED)
    ids = np.array(data.task_ids)
    chosen = list(dict.fromkeys(data.task_ids))
    chosen = chosen[::max(1, len(chosen) // tasks)][:tasks]
    pick = []
    for t in chosen:
        for k in heldout.KINDS:
            idx = np.flatnonzero((ids == t) & (data.kinds == k) & data.valid)
            pick += list(rng.choice(idx, min(per_kind, len(idx)), replace=False))
    pick = np.sort(np.array(pick, dtype=np.int64))
    sub = data.subset(np.isin(np.arange(len(ids)), pick))
    share = {k: (data.valid & (data.kinds == k)).sum() / max((sub.kinds == k).sum(), 1) for k in heldout.KINDS}
    return sub, np.array([share[k] for k in sub.kinds], dtype=np.float64)


def ranked(expert, task_id: str, known: np.ndarray, attempts: int) -> int | None:
    """First attempt (1-based) that solves among `attempts` in rank order."""
    actions = action_set()[:RANK_SIZE]
    cols = np.flatnonzero(valid_mask(load_scene(task_id), actions))
    order = cols[np.argsort(-expert.p_success(task_id, actions[cols]), kind="stable")][:attempts]
    for i, c in enumerate(order):
        status = known[c] if known[c] != UNKNOWN else statuses_of(task_id, actions[c:c + 1])[0]
        if status == SOLVED:
            return i + 1
    return None


def diagram(path: Path, bins: list, title: str) -> None:
    """A small reliability diagram (PNG): mean MC p against mean predicted p per bin."""
    from PIL import Image, ImageDraw

    size, pad = 320, 40
    img = Image.new("RGB", (size, size), "white")
    d = ImageDraw.Draw(img)
    span = size - 2 * pad

    def xy(px: float, py: float) -> tuple[float, float]:
        return pad + px * span, size - pad - py * span

    d.rectangle([xy(0, 1), xy(1, 0)], outline="black")
    d.line([xy(0, 0), xy(1, 1)], fill=(160, 160, 160))
    for mp, mt, w in bins:
        r = 3 + 12 * w ** 0.5
        x, y = xy(mp, mt)
        d.ellipse([x - r, y - r, x + r, y + r], outline=(200, 30, 30), width=2)
    d.text((pad, 10), title, fill="black")
    d.text((pad, size - 28), "predicted p (bin mean); circle area ~ share of actions", fill="black")
    d.text((4, pad - 14), "MC p", fill="black")
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path)


def without_memory(expert: StackedExpert) -> StackedExpert:
    """The same networks with no memory of training rollouts."""
    return StackedExpert(expert.base, expert.base_offset, expert.net, expert.vocab, expert.split, expert.device,
                         expert.blend, None)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--weights-dir", type=Path, default=Path(__file__).resolve().parents[1] / "expert" / "weights")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--mc-tasks", type=int, default=25)
    parser.add_argument("--mc-per-kind", type=int, default=8)
    parser.add_argument("--ceiling-k", type=int, default=64)
    parser.add_argument("--pass-every", type=int, default=0)
    parser.add_argument("--auccess-tasks", type=int, default=0)
    parser.add_argument("--diagram", type=Path, default=None)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--unseen-tasks", type=int, default=None, help="first N tasks of the unseen set (default all)")
    parser.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    args = parser.parse_args()
    max_tasks = 20 if args.quick else None
    if args.quick:
        args.mc_tasks, args.mc_per_kind, args.ceiling_k = 10, 4, 16
    torch.set_num_threads(1)
    start = time.perf_counter()
    full = load_path(args.weights_dir / "full.pt", "full")
    report: dict = {"benchmark": "expert_quality", "weights": str(args.weights_dir), "heldout_version": heldout.VERSION,
                    "engine": engine_tag()}
    inside = heldout.build("in-sample", jobs=args.jobs, max_tasks=max_tasks)
    p_in, cpu = scores_of(full, inside)
    learned = {"full": table(p_in, inside)}
    if isinstance(full, StackedExpert) and full.memory is not None:
        learned["full_network"] = table(scores_of(without_memory(full), inside)[0], inside)
    report["learned"] = learned
    report["ece_label"] = round(ece(p_in[inside.valid], inside.solved[inside.valid].astype(float))[0], 4)

    sub, w = sample(inside, args.mc_tasks, args.mc_per_kind)
    p_sub, _ = scores_of(full, sub)
    copies, per_rollout = copies_solved(sub, 16, MC_SIGMA, 0)
    ceiling_copies, _ = copies_solved(sub, args.ceiling_k, CEILING_SIGMA, 1)
    gates = {"full": p_sub, "mc_k4": copies[:, :4].mean(1), "mc_k16": copies.mean(1),
             "hybrid": (HYBRID_PRIOR * p_sub + copies[:, :HYBRID_K].sum(1)) / (HYBRID_PRIOR + HYBRID_K),
             "ceiling": ceiling_copies.mean(1)}
    learned_ms = 1000 * cpu / max(len(p_in), 1)
    cost = {"full": learned_ms, "mc_k4": 4000 * per_rollout, "mc_k16": 16000 * per_rollout,
            "hybrid": learned_ms + HYBRID_K * 1000 * per_rollout, "ceiling": args.ceiling_k * 1000 * per_rollout}
    tables = {g: table(p, sub, w) for g, p in gates.items()}
    ceiling = tables["ceiling"]
    for g, t in tables.items():
        t["share"] = {k: round(v / ceiling[k], 3) for k, v in t.items() if k in ceiling and np.isfinite(v)
                      and isinstance(v, float) and ceiling[k] > 0}
        t["cost_ms"] = round(cost[g], 4)
    e, bins = ece(p_sub, gates["mc_k16"], w)
    report["sample"] = {"tasks": args.mc_tasks, "per_kind": args.mc_per_kind, "pairs": len(sub.solved),
                        "ceiling": {"k": args.ceiling_k, "sigma": CEILING_SIGMA}, "gates": tables}
    report["ece_mc"] = round(e, 4)
    if args.diagram:
        diagram(args.diagram, bins, f"full: ECE vs MC p (K=16) = {e:.3f}")

    unseen = heldout.build("unseen", jobs=args.jobs, max_tasks=args.unseen_tasks or max_tasks)
    report["sets"] = {d.name: {k: [int((d.valid & (d.kinds == k)).sum()), int((d.solved & (d.kinds == k)).sum())]
                               for k in heldout.KINDS} for d in (inside, unseen)}
    learned["cross1_unseen"] = table(scores_of(load_path(args.weights_dir / "cross1.pt", "cross1"), unseen)[0], unseen)
    if args.pass_every:
        cache = load(args.cache_dir) if args.cache_dir.exists() else None
        rows = {t: i for i, t in enumerate(cache.task_ids)} if cache else {}
        pass1, aucc = {}, {}
        for n in (1, 2, 3):
            expert = load_path(args.weights_dir / f"cross{n}.pt", f"cross{n}")
            tasks = split_task_ids(f"cross{n}-test")
            known = (lambda t: cache.statuses[rows[t]]) if cache else (lambda t: np.full(RANK_SIZE, UNKNOWN, np.int8))
            pass1[f"set{n}"] = round(float(np.mean([ranked(expert, t, known(t), 1) is not None
                                                     for t in tasks[::args.pass_every]])), 4)
            if args.auccess_tasks:
                part = tasks[::max(1, len(tasks) // args.auccess_tasks)][:args.auccess_tasks]
                aucc[f"set{n}"] = round(100 * auccess([ranked(expert, t, known(t), MAX_ATTEMPTS) for t in part]), 1)
        report["pass@1"] = pass1
        if aucc:
            report["auccess"] = aucc
    report["seconds"] = round(time.perf_counter() - start, 1)
    report["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                      text=True).stdout.strip()
    print(json.dumps(report))


if __name__ == "__main__":
    main()
