"""Mutation score by module from mutmut's records (mutants/**/*.meta), as a Markdown table.

Usage: python benchmarks/mutation_summary.py [--mutants mutants] [--survivors]   (after `mutmut run`;
`make mutation`)

mutmut records each mutant's test exit code; its own table (`mutmut.stats.status_by_exit_code`) names
what the code means. Killed: some test failed (a timeout counts, as mutmut counts it). Survived: every
test passed with the change. No tests: no test of the selection calls the mutated function. The score
is killed / (killed + survived + no tests): a mutant no test reaches is a miss, not a kill. `mutmut show
NAME` prints a mutant's change.

`--earlier DIR` (repeatable, newest first) adds an earlier run's records (a copy of its
mutants/**/*.meta): a mutant that any run killed counts as killed, and one this run did not check keeps
its newest earlier result. This is sound only while the tests of the selection were only added to
between the runs (a test that killed it still runs).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from mutmut.stats import status_by_exit_code

KILLED = frozenset({"killed", "timeout", "caught by type check"})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutants", type=Path, default=Path("mutants"))
    parser.add_argument("--survivors", action="store_true", help="list the surviving and untested mutants")
    parser.add_argument("--earlier", type=Path, action="append", default=[], help="an earlier run's mutants/")
    args = parser.parse_args()
    earlier: dict[str, str] = {}  # name -> "killed" if any earlier run killed it, else its newest result
    for folder in args.earlier:
        for meta in folder.rglob("*.py.meta"):
            for name, code in json.loads(meta.read_text()).get("exit_code_by_key", {}).items():
                status = status_by_exit_code[code]
                if status in KILLED:
                    earlier[name] = "killed"
                elif status != "not checked":
                    earlier.setdefault(name, status)
    rows: dict[str, Counter] = {}
    missed: list[tuple[str, str]] = []
    for meta in sorted(args.mutants.rglob("*.py.meta")):
        module = str(meta.relative_to(args.mutants))[: -len(".meta")]
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        counts = rows.setdefault(module, Counter())
        for name, code in codes.items():
            status = status_by_exit_code[code]
            if name in earlier and (status == "not checked" or earlier[name] == "killed"):
                status = earlier[name]
            kind = "killed" if status in KILLED else status
            counts[kind] += 1
            if kind in ("survived", "no tests"):
                missed.append((kind, name))
    print("| module | mutants | killed | survived | no tests | not run | score |")
    print("|---|---|---|---|---|---|---|")
    total: Counter = Counter()
    for module, counts in rows.items():
        if sum(counts.values()) == 0:
            continue
        total.update(counts)
        print(_row(module, counts))
    print(_row("**all**", total))
    if args.survivors:
        for kind, name in missed:
            print(f"- {kind}: `{name}`")


def _row(name: str, counts: Counter) -> str:
    run = counts["killed"] + counts["survived"] + counts["no tests"]
    score = f"{counts['killed'] / run:.1%}" if run else "-"
    return (f"| {name} | {sum(counts.values())} | {counts['killed']} | {counts['survived']} | {counts['no tests']} | "
            f"{counts['not checked']} | {score} |")


if __name__ == "__main__":
    main()
