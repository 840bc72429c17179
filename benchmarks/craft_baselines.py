"""What chance scores on a CRAFT question set: blind baselines and the answer distribution per category.

    .venv/bin/python benchmarks/craft_baselines.py [--questions FILE] [--table]

Default: the shipped evaluation set (sim/data/craft/eval/questions.jsonl.gz). Prints one JSON line
(commit, question file, per category: questions, majority and random accuracy in percent, the answer
distribution), or Markdown tables with `--table`. The baselines are `sim.craft.questions.baselines`
(majority per template and a uniform pick among its answers, both learnt on the other half of the
videos; overall is the mean of the categories, as the paper's table).
"""

from __future__ import annotations

import argparse
import gzip
import json
import subprocess
from pathlib import Path

from sim.craft.questions.baselines import baseline_table, format_table
from sim.craft.questions.dataset import summary
from sim.craft.questions.tasks import shipped_dir


def _read(path: Path) -> list[dict]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--questions", type=Path, default=shipped_dir() / "questions.jsonl.gz")
    parser.add_argument("--table", action="store_true")
    args = parser.parse_args()
    questions = _read(args.questions)
    table, answers = baseline_table(questions), summary(questions)
    if args.table:
        print(format_table(table))
        for category, row in answers.items():
            shares = ", ".join(f"{a} {100 * n / row['questions']:.1f}%" for a, n in row["answers"].items())
            print(f"- {category} ({row['questions']}): {shares}")
        return
    print(json.dumps({"commit": _commit(), "questions": args.questions.name, "baselines": table,
                      "answers": answers}))


if __name__ == "__main__":
    main()
