"""Offline training of the success classifier on the action cache, with balanced batches (PHYRE's DQN recipe).

Like PHYRE's `agents/neural_agent.py` (offline DQN on a simulation cache): each update draws scenes
of the training tasks and, per scene, a fixed share of its solving actions and the rest failing ones,
with a binary cross-entropy loss on the success logit. Because batches over-sample successes, the
logit is shifted afterwards by log-odds(cache success rate) - log-odds(batch success rate) so that
p_success is calibrated to the cache (Bayes prior shift).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from expert.cache import DEFAULT_CACHE_DIR, NOT_SOLVED, SOLVED, CacheStatuses, load
from expert.eval import evaluate_model, evaluate_oracle, evaluate_random
from expert.model import DEFAULT_HIDDEN, DEFAULT_WIDTH, ExpertNet, ModelConfig, observation, save_checkpoint
from sim.phyre.tasks import all_task_ids, load_scene, split_task_ids

MIRROR_SHIFT = 1.0 / 255  # a mirrored ball centre: 256 - x px, i.e. a0' = 1 - a0 + 1/255 (x = a0 * 255)
OBS_CACHE = "observations-{}.npy"  # in the cache folder: every task's observation, keyed by a fingerprint
FINGERPRINT_TASKS = 5  # observations hashed to detect a change in `sim.render` (every 500th task)
TRAIN_EVAL_TASKS = 250  # tasks of the training split scored in-sample when a split has no test side


@dataclass(frozen=True, slots=True)
class TrainConfig:
    """Every training option (stored in the checkpoint and the model card)."""

    split: str = "full"
    steps: int = 3000
    scenes_per_batch: int = 16
    actions_per_scene: int = 64
    positive_fraction: float = 0.25
    lr: float = 2e-3
    weight_decay: float = 1e-3
    warmup: int = 100
    eval_every: int = 500
    mirror: bool = True
    columns: int | None = None  # cache columns used (default: all simulated on every task)
    seed: int = 0
    width: int = DEFAULT_WIDTH
    hidden: int = DEFAULT_HIDDEN


def split_sides(split: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Train and test task ids of a training split: full, cross1-3, within-F, cross-F (test empty for full)."""
    if split == "full":
        return all_task_ids(), ()
    return split_task_ids(f"{split}-train"), split_task_ids(f"{split}-test")


def observations(cache_dir: Path = DEFAULT_CACHE_DIR) -> torch.Tensor:
    """Observations of all tasks (2500 x 7 x 64 x 64 uint8), computed once and kept in the cache folder.

    The file name carries a hash of a few tasks' observations, so a change in the renderer makes a
    fresh file instead of training on stale pictures.
    """
    ids = all_task_ids()
    probe = [observation(load_scene(t)) for t in ids[::len(ids) // FINGERPRINT_TASKS]]
    path = cache_dir / OBS_CACHE.format(hashlib.md5(np.stack(probe).tobytes()).hexdigest()[:10])
    if path.exists():
        return torch.from_numpy(np.load(path))
    obs = np.stack([observation(load_scene(t)) for t in tqdm(all_task_ids(), desc="observations")])
    cache_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npy")
    np.save(tmp, obs)
    os.replace(tmp, path)
    return torch.from_numpy(obs)


def _batch(rng: np.random.Generator, cache: CacheStatuses, rows: np.ndarray,
           positives: list[np.ndarray], negatives: list[np.ndarray], config: TrainConfig
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pick = rng.integers(len(rows), size=config.scenes_per_batch)
    n = config.actions_per_scene
    cols = np.empty((len(pick), n), dtype=np.int64)
    labels = np.zeros((len(pick), n), dtype=np.float32)
    for i, p in enumerate(pick):
        pos, neg = positives[p], negatives[p]
        n_pos = int(round(n * config.positive_fraction)) if pos.size else 0
        n_pos = n if not neg.size else n_pos
        if n_pos:
            cols[i, :n_pos] = rng.choice(pos, size=n_pos)
        if n - n_pos:
            cols[i, n_pos:] = rng.choice(neg, size=n - n_pos)
        labels[i, :n_pos] = 1.0
    return rows[pick], cols, labels


def _logit(p: float) -> float:
    p = min(max(p, 1e-6), 1 - 1e-6)
    return math.log(p / (1 - p))


def train(config: TrainConfig, out: Path, cache_dir: Path = DEFAULT_CACHE_DIR, log: Path | None = None,
          progress: bool = True, command: str = "") -> dict:
    """Train one model and write its checkpoint to `out` (and a model card beside it). Returns the card data."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    cache = load(cache_dir)
    columns = config.columns or cache.simulated_columns()
    train_ids, test_ids = split_sides(config.split)
    rows = cache.rows(train_ids)
    statuses = cache.statuses[rows, :columns]
    positives = [np.flatnonzero(s == SOLVED) for s in statuses]
    negatives = [np.flatnonzero(s == NOT_SOLVED) for s in statuses]
    keep = np.array([p.size + n.size > 0 for p, n in zip(positives, negatives, strict=True)])
    rows = rows[keep]
    positives = [p for p, k in zip(positives, keep, strict=True) if k]
    negatives = [n for n, k in zip(negatives, keep, strict=True) if k]
    n_pos = sum(p.size for p in positives)
    n_valid = n_pos + sum(n.size for n in negatives)
    obs_all = observations(cache_dir)
    actions_all = torch.tensor(cache.actions, dtype=torch.float32)
    eval_ids = test_ids or tuple(np.random.default_rng(config.seed).choice(train_ids, TRAIN_EVAL_TASKS, replace=False))

    model = ExpertNet(ModelConfig(width=config.width, hidden=config.hidden))
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: min(1.0, (s + 1) / config.warmup)
                                              * 0.5 * (1 + math.cos(math.pi * min(s, config.steps) / config.steps)))
    history: list[dict] = []
    label_sum = 0.0
    label_count = 0
    losses: list[float] = []
    start = time.perf_counter()
    if log:
        log.parent.mkdir(parents=True, exist_ok=True)
    logf = log.open("a") if log else None
    bar = tqdm(range(1, config.steps + 1), desc=f"train {config.split}", disable=not progress)
    for step in bar:
        model.train()
        b_rows, b_cols, b_labels = _batch(rng, cache, rows, positives, negatives, config)
        obs = obs_all[b_rows]
        acts = actions_all[b_cols]
        if config.mirror:
            flip = torch.from_numpy(rng.uniform(size=len(b_rows)) < 0.5)
            obs = torch.where(flip[:, None, None, None], obs.flip(-1), obs)
            mirrored = acts.clone()
            mirrored[..., 0] = (1 - acts[..., 0] + MIRROR_SHIFT).clamp(0, 1)
            acts = torch.where(flip[:, None, None], mirrored, acts)
        logits = model.score(model.encode(obs), acts)
        target = torch.from_numpy(b_labels)
        loss = F.binary_cross_entropy_with_logits(logits, target)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(loss.item())
        label_sum += float(b_labels.sum())
        label_count += b_labels.size
        if step % config.eval_every == 0 or step == config.steps:
            result = evaluate_model(model, obs_all, cache, eval_ids, columns)
            entry = {"step": step, "loss": float(np.mean(losses[-config.eval_every:])),
                     "eval_tasks": "test" if test_ids else "train (in-sample)", **result.to_dict(),
                     "seconds": round(time.perf_counter() - start, 1)}
            history.append(entry)
            bar.write(json.dumps(entry))
            if logf:
                logf.write(json.dumps({"split": config.split, **entry}) + "\n")
                logf.flush()
    bar.close()
    if logf:
        logf.close()
    offset = _logit(n_pos / max(n_valid, 1)) - _logit(label_sum / max(label_count, 1))
    final = evaluate_model(model, obs_all, cache, eval_ids, columns)
    meta = {
        "train_config": asdict(config),
        "cache": {"dir": str(cache_dir), "columns": columns, "train_tasks": int(len(rows)),
                  "valid_pairs": int(n_valid), "solved_pairs": int(n_pos)},
        "eval": {"tasks": "test" if test_ids else "train (in-sample)", "n_tasks": len(eval_ids),
                 "model": final.to_dict(),
                 "random": evaluate_random(cache, eval_ids, columns).to_dict(),
                 "oracle": evaluate_oracle(cache, eval_ids, columns).to_dict()},
        "history": history,
        "seconds": round(time.perf_counter() - start, 1),
        "threads": torch.get_num_threads(),
        "command": command,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out, model, step=config.steps, seed=config.seed, logit_offset=offset, meta=meta)
    write_card(out.with_suffix(".md"), config, meta, offset)
    return meta


def write_card(path: Path, config: TrainConfig, meta: dict, offset: float) -> None:
    """A short model card beside the checkpoint."""
    ev = meta["eval"]
    c = meta["cache"]
    lines = [
        f"# expert weights: `{config.split}`",
        "",
        f"- **Data**: action cache `{c['dir']}`, first {c['columns']} actions of the shared set "
        f"(seed 0) on {c['train_tasks']} training tasks of split `{config.split}`: {c['valid_pairs']:,} valid "
        f"pairs, {c['solved_pairs']:,} solved (our Box2D simulator, `sim.phyre.rollout.run`).",
        f"- **Updates**: {config.steps} AdamW steps, {config.scenes_per_batch} scenes x "
        f"{config.actions_per_scene} actions, {config.positive_fraction:.0%} solving actions per scene, "
        f"lr {config.lr} cosine, mirror augmentation {'on' if config.mirror else 'off'}; "
        f"{meta['seconds']} s on {meta['threads']} CPU thread(s).",
        f"- **Seed**: {config.seed}. **Model**: width {config.width}, hidden {config.hidden}. "
        f"**Logit offset** (prior shift): {offset:+.3f}.",
        f"- **Metrics** on {ev['n_tasks']} {ev['tasks']} tasks, ranking the {c['columns']} cached actions "
        f"(AUCCESS in %, Pass@k as fractions):",
        "",
        "| ranker | AUCCESS | Pass@1 | Pass@3 | Pass@5 |",
        "|---|---|---|---|---|",
    ]
    for name in ("model", "random", "oracle"):
        r = ev[name]
        lines.append(f"| {name} | {r['auccess']} | {r['pass@1']} | {r['pass@3']} | {r['pass@5']} |")
    lines += ["", f"- **Command**: `{meta['command']}`", ""]
    path.write_text("\n".join(lines))
