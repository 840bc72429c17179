"""Fidelity of our PHYRE simulator against the official PHYRE (the phyre 0.2.2 wheel) and its dev set.

Usage: python benchmarks/fidelity_phyre.py [--data PHYRE_DEV.jsonl] [--workers 2]
            [--engine native|pybox2d] [--phyre-python V/bin/python] [--uniform 2] [--near 2]

Prints one JSON line. `dev`: on the development set (actions the real PHYRE simulated, with the
first body the ball touched): status agreement, share of PHYRE-SOLVED actions we solve too, INVALID
agreement, first-contact agreement (on actions both call valid), solved-step agreement, and the
status mismatches per template. With --phyre-python (a Python 3.9 venv with `phyre==0.2.2` from
PyPI, benchmarks/phyre_official.py), also `official`: the same status shares against the official
wheel's `simulate_action(need_images=False)` on `--uniform` uniform actions in [0, 1]^3 and `--near`
perturbed stored solutions on every one of the 2,500 tasks (the wheel exposes no contacts, so first
contact is judged on the dev set only), and `stored_solutions`: the share of PHYRE's stored ball-tier
solutions that solve here and in the wheel.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import phyre_official  # noqa: E402

import sim.phyre.rollout as rollout  # noqa: E402
from sim.phyre.tasks import all_task_ids  # noqa: E402

# The development set (docs/phyre.md): JSONL rows of actions simulated by the real PHYRE, named by --data
# or $VAORA_PHYRE_DEV, else shared/reference/phyre_dev.jsonl beside the checkout when it is there.
BESIDE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "phyre_dev.jsonl"
DEFAULT_DATA = os.environ.get("VAORA_PHYRE_DEV") or (BESIDE if BESIDE.is_file() else None)
SEED = 20261219  # the official comparison's actions (uniform draws and solution noise)


def _status(rollout) -> str:
    if rollout.invalid_reason is not None:
        return "INVALID"
    return "SOLVED" if rollout.trace.solved else "NOT_SOLVED"


def judge(line: str) -> tuple[str, str, int | None, int | None, bool, str]:
    """(reference status, our status, reference first contact, our first contact, steps agree, task)."""
    ref = json.loads(line)
    ours = rollout.run(ref["task_id"], ref["action"], "normalized")
    ours_fc = None
    if ours.trace is not None and ours.trace.first_contact:
        ours_fc = ours.trace.first_contact[0]
    steps_agree = ours.trace is not None and ours.trace.steps == ref.get("steps_simulated")
    return ref["status"], _status(ours), ref.get("first_contact_body"), ours_fc, steps_agree, ref["task_id"]


def our_status(item: tuple[str, list[float]]) -> str:
    return _status(rollout.run(item[0], item[1], "normalized"))


def _init(engine: str | None) -> None:
    if engine is not None:
        rollout.ENGINE = rollout.make_engine(engine)


def _shares(pairs: list[tuple[str, str]]) -> dict:
    """Status agreement, SOLVED reproduced and INVALID agreement of (reference, ours) pairs."""
    solved = [p for p in pairs if p[0] == "SOLVED"]
    invalid = [p for p in pairs if "INVALID" in p]
    return {
        "actions": len(pairs),
        "status_agreement": sum(a == b for a, b in pairs) / max(1, len(pairs)),
        "solved_reproduced": sum(b == "SOLVED" for _, b in solved) / max(1, len(solved)),
        "invalid_agreement": sum(a == b for a, b in invalid) / max(1, len(invalid)),
        "counts": {"solved_ref": len(solved), "invalid_either": len(invalid),
                   "status_mismatches": sum(a != b for a, b in pairs),
                   "transitions": dict(Counter(f"{a}->{b}" for a, b in pairs if a != b))},
    }


def _by_template(pairs: list[tuple[str, str]], tasks: list[str]) -> dict[str, int]:
    return dict(sorted(Counter(t[:5] for (a, b), t in zip(pairs, tasks, strict=True) if a != b).items()))


def dev_set(pool: ProcessPoolExecutor, path: Path, limit: int) -> dict:
    lines = path.read_text().splitlines()
    lines = lines[:limit] if limit else lines
    rows = list(pool.map(judge, lines, chunksize=64))
    pairs = [(r[0], r[1]) for r in rows]
    valid = [r for r in rows if r[0] != "INVALID" and r[1] != "INVALID"]
    both_solved = [r for r in rows if r[0] == r[1] == "SOLVED"]
    return {
        "data": path.name, **_shares(pairs),
        "first_contact_agreement": sum(r[2] == r[3] for r in valid) / max(1, len(valid)),
        "solved_steps_agreement": sum(r[4] for r in both_solved) / max(1, len(both_solved)),
        "valid_both": len(valid),
        "mismatches_by_template": _by_template(pairs, [r[5] for r in rows]),
    }


def official(pool: ProcessPoolExecutor, python: str, uniform: int, near: int) -> dict:
    ids = all_task_ids()
    rng = np.random.default_rng(SEED)
    sets = {
        "uniform": [(t, rng.random(3).tolist()) for t in ids for _ in range(uniform)],
        "near_solution": phyre_official.perturbed_solutions(python, ids, near, SEED),
    }
    out: dict = {"phyre": phyre_official.version(python)}
    for name, items in sets.items():
        theirs = phyre_official.statuses(python, items)
        ours = list(pool.map(our_status, items, chunksize=32))
        pairs = list(zip(theirs, ours, strict=True))
        out[name] = {**_shares(pairs), "mismatches_by_template": _by_template(pairs, [t for t, _ in items])}
    solutions = phyre_official.stored_solutions(python, ids)
    theirs = phyre_official.statuses(python, solutions)
    ours = list(pool.map(our_status, solutions, chunksize=16))
    out["stored_solutions"] = {
        "n": len(solutions),
        "solved_here": sum(s == "SOLVED" for s in ours) / len(solutions),
        "solved_by_official": sum(s == "SOLVED" for s in theirs) / len(solutions),
        "failing_here": [[t, a] for (t, a), s in zip(solutions, ours, strict=True) if s != "SOLVED"],
    }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA,
                        help="the dev set's JSONL (default $VAORA_PHYRE_DEV, else the one beside the checkout)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--limit", type=int, default=0, help="use only the first N dev-set lines")
    parser.add_argument("--engine", choices=rollout.ENGINES, default=None, help="default: native when installed")
    parser.add_argument("--phyre-python", default=phyre_official.DEFAULT_PYTHON,
                        help="a Python with phyre==0.2.2 (default $VAORA_PHYRE_PYTHON)")
    parser.add_argument("--uniform", type=int, default=2, help="uniform actions a task for the official comparison")
    parser.add_argument("--near", type=int, default=2, help="perturbed stored solutions a task (official)")
    args = parser.parse_args()
    if args.data is None and args.phyre_python is None:
        parser.error("give --data and/or --phyre-python")
    engine = args.engine or type(rollout.ENGINE).__name__
    start = time.perf_counter()
    result: dict = {"benchmark": "fidelity_phyre", "engine": engine}
    with ProcessPoolExecutor(args.workers, initializer=_init, initargs=(args.engine,)) as pool:
        if args.data is not None:
            result["dev"] = dev_set(pool, args.data, args.limit)
        if args.phyre_python is not None:
            result["official"] = official(pool, args.phyre_python, args.uniform, args.near)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    result.update({"seconds": round(time.perf_counter() - start, 1), "python": platform.python_version(),
                   "commit": commit})
    print(json.dumps(result))


if __name__ == "__main__":
    main()
