"""How well the shipped experts rank and how calibrated they are, on fixed held-out actions; one JSON line.

Usage: python benchmarks/expert_quality.py [--weights-dir expert/weights] [--pass-every 1] [--mc-actions 200]
       [--auccess-tasks 0] [--diagram runs/reliability-full.png] [--jobs 1]

- `auc_in_sample`: ROC AUC (SOLVED vs not) of `full`'s p on the `in-sample` held-out set
  (`expert.heldout`: 125 tasks, 5 per template, x 200 fresh valid actions, seeds apart from the cache).
- `auc_unseen`: the same for `cross1` on the `unseen` set (125 tasks of the paper's Testing Set 1).
- `pass@1`: for each paper test set N, `crossN` ranks the first 10,000 actions of the shared set
  (INVALID ones dropped), the top one is simulated (the first attempt is valid); fraction solved.
  `--pass-every k` keeps every k-th test task (default all 500; 0 skips Pass@1).
- `auccess`: PHYRE's AUCCESS (up to 100 valid attempts in rank order) on `--auccess-tasks` tasks of
  each test set (0 = skipped: it costs up to 100 rollouts per task).
- `ece_mc`: expected calibration error of `full`'s p against the MC expert's p (K = 16, sigma 0.02)
  on a stratified sample of the in-sample set (`--mc-actions`, half solving, half not, reweighted to
  the set's own mix), 10 equal-width bins; `ece_label` against the 0/1 outcomes of all its pairs.
- `mc`: ROC AUC of the MC expert at K = 1, 4, 16 and of a hybrid (learned p as a prior worth 2
  rollouts, updated by K = 4 rollouts) on the same stratified sample (AUC is unchanged in
  expectation by sampling each class separately); `seconds_per_rollout` for their cost.
Held-out outcomes are simulated once and kept in runs/expert-heldout/ (first run: ~50,000 rollouts).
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
from expert.cache import DEFAULT_CACHE_DIR, SOLVED, UNKNOWN, action_set, load, status_of  # noqa: E402
from expert.eval import auccess  # noqa: E402
from expert.mc import jittered  # noqa: E402
from expert.validity import valid_mask  # noqa: E402
from expert.weights import load_path  # noqa: E402
from sim.phyre.tasks import load_scene, split_task_ids  # noqa: E402

RANK_SIZE = 10_000
MAX_ATTEMPTS = 100
BINS = 10
MC_KS = (1, 4, 16)
HYBRID_PRIOR = 2.0  # the learned p counts as this many rollouts
SEED = 20261214


def roc_auc(scores: np.ndarray, labels: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Area under the ROC curve (ties count half), optionally weighted."""
    w = np.ones(len(scores)) if weights is None else weights
    order = np.argsort(scores, kind="stable")
    s, y, w = scores[order], labels[order].astype(bool), w[order]
    _, start = np.unique(s, return_index=True)
    groups = np.split(np.arange(len(s)), start[1:])
    neg_below = 0.0
    total = 0.0
    for g in groups:
        wp, wn = w[g][y[g]].sum(), w[g][~y[g]].sum()
        total += wp * (neg_below + wn / 2)
        neg_below += wn
    return float(total / max(w[y].sum() * w[~y].sum(), 1e-12))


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


def set_scores(expert, data: heldout.HeldOut) -> np.ndarray:
    ids = np.array(data.task_ids)
    out = np.zeros(len(ids))
    for t in dict.fromkeys(data.task_ids):
        m = ids == t
        out[m] = expert.p_success(t, data.actions[m])
    return out


def ranked(expert, task_id: str, known: np.ndarray, attempts: int) -> tuple[int | None, int]:
    """First attempt (1-based) that solves among `attempts` in rank order, and the rollouts it cost."""
    actions = action_set()[:RANK_SIZE]
    cols = np.flatnonzero(valid_mask(load_scene(task_id), actions))
    order = cols[np.argsort(-expert.p_success(task_id, actions[cols]), kind="stable")][:attempts]
    cost = 0
    for i, c in enumerate(order):
        status = known[c]
        if status == UNKNOWN:
            status = status_of(task_id, actions[c])
            cost += 1
        if status == SOLVED:
            return i + 1, cost
    return None, cost


def mc_outcomes(data: heldout.HeldOut, index: np.ndarray) -> np.ndarray:
    """Solved flags (len(index) x 16) of the MC expert's jittered copies (INVALID copies fail)."""
    out = np.zeros((len(index), MC_KS[-1]), bool)
    for n, i in enumerate(index):
        task = data.task_ids[i]
        copies = jittered(data.actions[i], MC_KS[-1])
        ok = valid_mask(load_scene(task), copies)
        out[n] = [bool(v) and status_of(task, a) == SOLVED for a, v in zip(copies, ok, strict=True)]
    return out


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


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--weights-dir", type=Path, default=Path(__file__).resolve().parents[1] / "expert" / "weights")
    parser.add_argument("--pass-every", type=int, default=1)
    parser.add_argument("--auccess-tasks", type=int, default=0)
    parser.add_argument("--mc-actions", type=int, default=200)
    parser.add_argument("--diagram", type=Path, default=None)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    experts = {s: load_path(args.weights_dir / f"{s}.pt", s) for s in ("full", "cross1", "cross2", "cross3")}
    report: dict = {"benchmark": "expert_quality", "weights": str(args.weights_dir)}
    inside = heldout.build("in-sample", jobs=args.jobs)
    p_in = set_scores(experts["full"], inside)
    unseen = heldout.build("unseen", jobs=args.jobs)
    report["auc_in_sample"] = round(roc_auc(p_in, inside.solved), 4)
    report["auc_unseen"] = round(roc_auc(set_scores(experts["cross1"], unseen), unseen.solved), 4)
    report["heldout"] = {"in_sample_pairs": len(p_in), "in_sample_solved": int(inside.solved.sum()),
                         "unseen_pairs": len(unseen.solved), "unseen_solved": int(unseen.solved.sum())}
    report["p_in_sample"] = {"median_solving": round(float(np.median(p_in[inside.solved])), 4),
                             "p90_failing": round(float(np.quantile(p_in[~inside.solved], 0.9)), 4)}
    report["ece_label"] = round(ece(p_in, inside.solved.astype(float))[0], 4)
    cache = load(args.cache_dir) if args.cache_dir.exists() else None
    pass1, auc_cess = {}, {}
    rows = {t: i for i, t in enumerate(cache.task_ids)} if cache else {}

    def known(task_id: str) -> np.ndarray:
        return cache.statuses[rows[task_id]] if cache else np.full(RANK_SIZE, UNKNOWN, np.int8)

    for n, split in enumerate(("cross1", "cross2", "cross3") if args.pass_every else (), 1):
        tasks = split_task_ids(f"{split}-test")
        firsts = [ranked(experts[split], t, known(t), 1)[0] for t in tasks[::args.pass_every]]
        pass1[f"set{n}"] = round(float(np.mean([f is not None for f in firsts])), 4)
        if args.auccess_tasks:
            sub = tasks[::max(1, len(tasks) // args.auccess_tasks)][:args.auccess_tasks]
            auc_cess[f"set{n}"] = round(100 * auccess([ranked(experts[split], t, known(t), MAX_ATTEMPTS)[0]
                                                       for t in sub]), 1)
    if args.pass_every:
        report["pass@1"] = pass1
        report["pass@1_tasks_per_set"] = len(split_task_ids("cross1-test")[::args.pass_every])
    if auc_cess:
        report["auccess"] = auc_cess
        report["auccess_tasks_per_set"] = args.auccess_tasks
    if args.mc_actions:
        rng = np.random.default_rng(SEED)
        pos, neg = np.flatnonzero(inside.solved), np.flatnonzero(~inside.solved)
        half = args.mc_actions // 2
        pick = np.concatenate([rng.choice(pos, min(half, len(pos)), replace=False), rng.choice(neg, half, replace=False)])
        weights = np.where(inside.solved[pick], len(pos) / min(half, len(pos)), len(neg) / half)
        t0 = time.process_time()
        copies = mc_outcomes(inside, pick)
        per_rollout = (time.process_time() - t0) / copies.size
        y = inside.solved[pick]
        mc16 = copies.mean(1)
        e, bins = ece(p_in[pick], mc16, weights)
        report["ece_mc"] = round(e, 4)
        report["mc"] = {"actions": len(pick), "seconds_per_rollout": round(per_rollout, 5)}
        for k in MC_KS:
            report["mc"][f"auc_k{k}"] = round(roc_auc(copies[:, :k].mean(1), y), 4)
        hybrid = (HYBRID_PRIOR * p_in[pick] + copies[:, :4].sum(1)) / (HYBRID_PRIOR + 4)
        report["mc"]["auc_learned"] = round(roc_auc(p_in[pick], y), 4)
        report["mc"]["auc_hybrid_k4"] = round(roc_auc(hybrid, y), 4)
        if args.diagram:
            diagram(args.diagram, bins, f"full: ECE vs MC p (K=16) = {e:.3f}")
    report["seconds"] = round(time.perf_counter() - start, 1)
    report["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                      text=True).stdout.strip()
    print(json.dumps(report))


if __name__ == "__main__":
    main()
