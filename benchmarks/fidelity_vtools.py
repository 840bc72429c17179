"""Virtual Tools fidelity: our pymunk 7 outcomes against the original Chipmunk-JS engine's.

Usage: python benchmarks/fidelity_vtools.py [--dev PLACEMENTS.jsonl] [--limit N]
                                            [--engine pymunk|chipmunk-js]

The dev set holds 5,763 human placements in the 18 Original levels, each replayed by the original
engine (`illegal`, `success`; 20 s; docs/vtools.md "The human placements and the test fixture").
Without --dev it reads `vtools_dev.jsonl` from `$VAORA_VTOOLS_DEV`, else from shared/reference/ in the
folder beside the checkout; the levels come from the folder `VAORA_VTOOLS_LEVELS` names
(docs/vtools.md "Levels"). We run each through `VToolsEnvironment.simulate` and print,
per level and overall: status agreement over SOLVED / NOT_SOLVED / INVALID, the share of the
engine's successes we reproduce, of its failures, and of its illegal placements. The last line is
one JSON object with the totals, machine, versions and commit.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pymunk  # noqa: E402

from sim.vtools import ENGINES, VToolsEnvironment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEV = Path(os.environ.get("VAORA_VTOOLS_DEV") or ROOT.parent / "shared" / "reference" / "vtools_dev.jsonl")
AIM_AGREEMENT = 0.985  # the project's aim: status agreement, illegal placements included
AIM_SUCCESSES = 0.95  # the project's aim: share of the engine's successes reproduced


def _reference(row: dict) -> str:
    return "INVALID" if row["illegal"] else ("SOLVED" if row["success"] else "NOT_SOLVED")


def _shares(c: Counter) -> dict:
    n = sum(c.values())
    out = {"n": n, "agreement": sum(v for (a, b), v in c.items() if a == b) / n if n else None}
    for status in ("SOLVED", "NOT_SOLVED", "INVALID"):
        ref = sum(v for (a, _), v in c.items() if a == status)
        out[f"{status.lower()}_reproduced"] = c[(status, status)] / ref if ref else None
        out[f"{status.lower()}_n"] = ref
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dev", type=Path, default=DEV)
    parser.add_argument("--limit", type=int, default=None, help="first N lines only (smoke runs)")
    parser.add_argument("--engine", choices=ENGINES, default="chipmunk-js")
    args = parser.parse_args()
    rows = [json.loads(line) for line in args.dev.read_text().splitlines() if line.strip()]
    rows = rows[: args.limit] if args.limit else rows
    env = VToolsEnvironment(args.engine)
    per_level: dict[str, Counter] = defaultdict(Counter)
    start = time.perf_counter()
    for row in rows:
        outcome = env.simulate(row["level"], row["pos"], "world", row["tool"])
        per_level[row["level"]][(_reference(row), outcome.action_status)] += 1
    seconds = time.perf_counter() - start
    total: Counter = Counter()
    for level in sorted(per_level):
        c = per_level[level]
        total.update(c)
        s = _shares(c)
        print(f"{level:14s} n={s['n']:5d} agreement={s['agreement']:.4f} "
              f"successes={c[('SOLVED', 'SOLVED')]}/{s['solved_n']} "
              f"failures={c[('NOT_SOLVED', 'NOT_SOLVED')]}/{s['not_solved_n']} "
              f"illegal={c[('INVALID', 'INVALID')]}/{s['invalid_n']}")
    s = _shares(total)
    print(json.dumps({
        "benchmark": "fidelity_vtools", "engine": args.engine, **s,
        "aims": {"agreement": AIM_AGREEMENT, "successes": AIM_SUCCESSES},
        "met": bool(s["agreement"] >= AIM_AGREEMENT and (s["solved_reproduced"] or 0) >= AIM_SUCCESSES),
        "confusion": {f"{a}->{b}": v for (a, b), v in sorted(total.items())},
        "seconds": seconds, "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(), "pymunk": pymunk.version,
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                 text=True, cwd=ROOT).stdout.strip(),
    }))


if __name__ == "__main__":
    main()
