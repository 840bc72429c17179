"""Mutation score by module from mutmut's records (mutants/**/*.meta), as a Markdown table.

Usage: python benchmarks/mutation_summary.py [--mutants mutants]   (after `mutmut run`; `make mutation`)

mutmut records each mutant's test exit code: non-zero means the tests noticed the change (killed),
0 means they passed with it (survived), none means it was not run. Survivors are listed by name;
`mutmut show NAME` prints the change.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mutants", type=Path, default=Path("mutants"))
    args = parser.parse_args()
    rows: dict[str, Counter] = {}
    survivors: list[str] = []
    for meta in sorted(args.mutants.rglob("*.py.meta")):
        module = str(meta.relative_to(args.mutants))[: -len(".meta")]
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        counts = rows.setdefault(module, Counter())
        for name, code in codes.items():
            if code is None:
                counts["not run"] += 1
            elif code == 0:
                counts["survived"] += 1
                survivors.append(name)
            else:
                counts["killed"] += 1
    print("| module | killed | survived | not run | score of those run |")
    print("|---|---|---|---|---|")
    total = Counter()
    for module, counts in rows.items():
        total.update(counts)
        run = counts["killed"] + counts["survived"]
        if run:
            print(f"| {module} | {counts['killed']} | {counts['survived']} | {counts['not run']} | "
                  f"{counts['killed'] / run:.1%} |")
    run = total["killed"] + total["survived"]
    print(f"| **all** | {total['killed']} | {total['survived']} | {total['not run']} | "
          f"{(total['killed'] / run if run else 0):.1%} |")
    for name in survivors:
        print(f"- survived: `{name}`")


if __name__ == "__main__":
    main()
