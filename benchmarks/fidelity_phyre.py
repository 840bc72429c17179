"""Fidelity of our PHYRE simulator against the real PHYRE (C++/Box2D) on a set of actions.

Usage: python benchmarks/fidelity_phyre.py [--data ../shared/reference/phyre_dev.jsonl] [--workers 2]

Prints one JSON line: status agreement, share of PHYRE-SOLVED actions we solve too, INVALID
agreement, and first-contact index agreement (on actions both call valid), plus counts.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.phyre.rollout import run  # noqa: E402

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "reference" / "phyre_dev.jsonl"


def _status(rollout) -> str:
    if rollout.invalid_reason is not None:
        return "INVALID"
    return "SOLVED" if rollout.trace.solved else "NOT_SOLVED"


def judge(line: str) -> tuple[str, str, int | None, int | None]:
    """(reference status, our status, reference first contact, our first contact)."""
    ref = json.loads(line)
    rollout = run(ref["task_id"], ref["action"], "normalized")
    ours_fc = None
    if rollout.trace is not None and rollout.trace.first_contact:
        ours_fc = rollout.trace.first_contact[0]
    return ref["status"], _status(rollout), ref.get("first_contact_body"), ours_fc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--limit", type=int, default=0, help="use only the first N lines")
    args = parser.parse_args()
    lines = args.data.read_text().splitlines()
    if args.limit:
        lines = lines[: args.limit]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(judge, lines, chunksize=64))
    elapsed = time.perf_counter() - start
    n = len(rows)
    solved = [r for r in rows if r[0] == "SOLVED"]
    invalid = [r for r in rows if (r[0] == "INVALID") or (r[1] == "INVALID")]
    valid = [r for r in rows if r[0] != "INVALID" and r[1] != "INVALID"]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    print(json.dumps({
        "benchmark": "fidelity_phyre",
        "data": args.data.name,
        "actions": n,
        "status_agreement": sum(r[0] == r[1] for r in rows) / n,
        "solved_reproduced": sum(r[1] == "SOLVED" for r in solved) / max(1, len(solved)),
        "invalid_agreement": sum(r[0] == r[1] for r in invalid) / max(1, len(invalid)),
        "first_contact_agreement": sum(r[2] == r[3] for r in valid) / max(1, len(valid)),
        "counts": {"solved_ref": len(solved), "invalid_either": len(invalid), "valid_both": len(valid),
                   "status_mismatches": sum(r[0] != r[1] for r in rows)},
        "seconds": round(elapsed, 1),
        "python": platform.python_version(),
        "commit": commit,
    }))


if __name__ == "__main__":
    main()
