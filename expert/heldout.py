"""Fixed held-out evaluation sets of every kind a trainer produces, simulated once and kept on disk.

Two task sets: `in-sample` = 125 tasks (every 20th id: 5 per template) that every shipped `full`
model trained on; `unseen` = 125 tasks of the paper's Testing Set 1 (every 4th id of `cross1-test`),
templates `cross1` never trained on. On each task, actions of these kinds (all drawn with seeds of
their own, none from the training cache's action set or its perturbations):

- `uniform`: `PER_TASK` valid actions uniform in [0, 1]^3.
- `near-<sigma>` for sigma in `NEAR_SIGMAS`: `NEAR_PER_SIGMA` Gaussian perturbations (clipped to
  [0, 1]) of the task's solving actions, a centre drawn uniformly for each. The solving actions are
  found fresh: those of the `uniform` actions, plus `SEARCH` draws from q ∝ p of the pixel model
  `cnn-full` over `SEARCH_POOL` fresh valid actions (so they include solutions no model trained on).
- `policy`: `POLICY_PER_TASK` actions, half within sigma 0.03 of a solving action, half uniform:
  what a policy partway through training samples.

A perturbed action may be INVALID (kept, flagged; scores leave it out). Tasks without any solving
action found have no near or policy actions. Outcomes are simulated per chunk of tasks, written
atomically under `runs/expert-heldout/v{VERSION}/` (git-ignored) with the engine that simulated them
(`expert.engine`; another engine's files are refused): a killed run resumes. Change
anything that alters the sets and VERSION must change with it.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from expert.cache import INVALID, SOLVED, save_shard, statuses_of
from expert.engine import check_same, engine_tag
from expert.validity import valid_mask
from sim.phyre.tasks import all_task_ids, load_scene, split_task_ids

VERSION = 2
DEFAULT_DIR = Path("runs/expert-heldout")
PER_TASK = 200
SETS = {"in-sample": 1_000_001, "unseen": 1_000_002}  # name -> action seed (far from the cache's seed 0)
NEAR_SIGMAS = (0.01, 0.03, 0.05)
NEAR_PER_SIGMA = 24
POLICY_PER_TASK = 24
POLICY_SIGMA = 0.03
SEARCH, SEARCH_POOL = 32, 2048
PROPOSAL = Path(__file__).parent / "weights" / "cnn-full.pt"
CHUNK_TASKS = 5
KINDS = ("uniform", *(f"near-{s}" for s in NEAR_SIGMAS), "policy")


@dataclass(frozen=True, slots=True)
class HeldOut:
    """One held-out set: per pair its task id, kind, action (N x 3), validity and solved flag."""

    name: str
    task_ids: tuple[str, ...]
    kinds: np.ndarray  # N str
    actions: np.ndarray
    valid: np.ndarray
    solved: np.ndarray

    def subset(self, mask: np.ndarray) -> HeldOut:
        """The pairs where `mask` holds."""
        return HeldOut(self.name, tuple(np.array(self.task_ids)[mask]), self.kinds[mask], self.actions[mask],
                       self.valid[mask], self.solved[mask])


def set_tasks(name: str) -> tuple[str, ...]:
    """The tasks of a held-out set."""
    if name == "in-sample":
        return all_task_ids()[::20]
    if name == "unseen":
        return split_task_ids("cross1-test")[::4]
    raise ValueError(f"unknown held-out set {name!r}; known: {', '.join(SETS)}")


def _rng(name: str, task_id: str, stream: int) -> np.random.Generator:
    return np.random.default_rng([SETS[name], all_task_ids().index(task_id), stream])


def _valid_uniform(rng: np.random.Generator, task_id: str, n: int) -> np.ndarray:
    kept, count = [], 0
    while count < n:
        draw = rng.uniform(size=(4 * n, 3))
        ok = draw[valid_mask(load_scene(task_id), draw)]
        kept.append(ok)
        count += len(ok)
    return np.concatenate(kept)[:n]


def task_actions(name: str, task_id: str, per_task: int = PER_TASK) -> np.ndarray:
    """The `uniform` actions of a task (same for every call; the stream of the first set version)."""
    index = all_task_ids().index(task_id)
    return _valid_uniform(np.random.default_rng([SETS[name], index]), task_id, per_task)


@cache
def _proposal():
    import torch

    from expert.weights import load_path

    torch.set_num_threads(1)
    return load_path(PROPOSAL)


def search_actions(name: str, task_id: str) -> np.ndarray:
    """SEARCH fresh actions drawn from q ∝ p_cnn-full (Gumbel top-k) over SEARCH_POOL fresh valid ones."""
    rng = _rng(name, task_id, 1)
    pool = _valid_uniform(rng, task_id, SEARCH_POOL)
    q = np.maximum(_proposal().p_success(task_id, pool), 1e-6)
    keys = np.log(q / q.sum()) + rng.gumbel(size=len(q))
    return pool[np.argsort(-keys)[:SEARCH]]


def around(name: str, task_id: str, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The near and policy actions of a task around its solving actions `centres` (k x 3): actions, kinds."""
    if not len(centres):
        return np.zeros((0, 3)), np.zeros(0, "<U9")
    rng = _rng(name, task_id, 2)
    parts, kinds = [], []
    for sigma in NEAR_SIGMAS:
        c = centres[rng.integers(len(centres), size=NEAR_PER_SIGMA)]
        parts.append(np.clip(c + rng.normal(size=c.shape) * sigma, 0.0, 1.0))
        kinds += [f"near-{sigma}"] * NEAR_PER_SIGMA
    half = POLICY_PER_TASK // 2
    c = centres[rng.integers(len(centres), size=half)]
    parts += [np.clip(c + rng.normal(size=c.shape) * POLICY_SIGMA, 0.0, 1.0),
              _valid_uniform(rng, task_id, POLICY_PER_TASK - half)]
    kinds += ["policy"] * POLICY_PER_TASK
    return np.concatenate(parts), np.array(kinds)


def _simulate_task(name: str, task_id: str) -> dict:
    uniform = task_actions(name, task_id)
    search = search_actions(name, task_id)
    first = statuses_of(task_id, np.concatenate([uniform, search]))
    centres = np.concatenate([uniform, search])[first == SOLVED]
    rest, rest_kinds = around(name, task_id, centres)
    statuses = np.concatenate([first[:len(uniform)], statuses_of(task_id, rest) if len(rest) else np.zeros(0, np.int8)])
    return {"actions": np.concatenate([uniform, rest]), "kinds": np.concatenate([["uniform"] * len(uniform), rest_kinds]),
            "statuses": statuses, "centres_found": len(centres)}


def _simulate(name: str, tasks: tuple[str, ...]) -> dict:
    parts = [_simulate_task(name, t) for t in tasks]
    return {"task_ids": np.concatenate([[t] * len(p["statuses"]) for t, p in zip(tasks, parts, strict=True)]),
            **{k: np.concatenate([p[k] for p in parts]) for k in ("actions", "kinds", "statuses")},
            "centres_found": np.array([p["centres_found"] for p in parts])}


def build(name: str, out_dir: Path = DEFAULT_DIR, jobs: int = 1, max_tasks: int | None = None) -> HeldOut:
    """Simulate what is missing of a held-out set (its first `max_tasks` tasks) and return it."""
    tasks = set_tasks(name)[:max_tasks]
    folder = out_dir / f"v{VERSION}" / name
    folder.mkdir(parents=True, exist_ok=True)
    chunks = [tasks[i:i + CHUNK_TASKS] for i in range(0, len(tasks), CHUNK_TASKS)]
    paths = [folder / f"c{i:03d}-{len(c)}.npz" for i, c in enumerate(chunks)]
    todo = [(c, p) for c, p in zip(chunks, paths, strict=True) if not p.exists()]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [(pool.submit(_simulate, name, c), p) for c, p in todo]
        for future, path in futures:
            save_shard(path, future.result(), engine_tag())
    data = [np.load(p) for p in paths]
    for d, p in zip(data, paths, strict=True):  # outcomes of another engine build are not these sets
        check_same(str(d["engine"]), str(p))
    statuses = np.concatenate([d["statuses"] for d in data])
    return HeldOut(name, tuple(np.concatenate([d["task_ids"] for d in data]).tolist()),
                   np.concatenate([d["kinds"] for d in data]), np.concatenate([d["actions"] for d in data]),
                   statuses != INVALID, statuses == SOLVED)
