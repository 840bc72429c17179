"""Blind baselines of a question set: what answering without looking scores, per category.

- `majority`: the most frequent answer of the question's template, learnt on the other half of the
  videos (two folds by video parity, so no question sees its own answer);
- `random`: a uniform pick among the answers that template took on the other half (its expected
  accuracy, computed exactly: no sampling).
Overall is the mean of the five categories, as the paper's table computes it (Table "CRAFT VQA":
38.34 = mean of 26.60, 41.70, 40.70, 42.00, 40.70).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

from sim.craft.questions.reference import CATEGORIES

BASELINES = ("majority", "random")


def _fit(rows: Sequence[Mapping[str, Any]]) -> dict[str, Counter[str]]:
    seen: dict[str, Counter[str]] = defaultdict(Counter)
    for q in rows:
        seen[q["template_id"]][str(q["answer_str"])] += 1
    return seen


def baseline_table(questions: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """{category | "overall": {"questions", "majority", "random"}}, accuracies in percent."""
    folds = [[q for q in questions if int(q["video_index"]) % 2 == k] for k in (0, 1)]
    hits: dict[str, dict[str, float]] = {c: {"questions": 0, "majority": 0.0, "random": 0.0} for c in CATEGORIES}
    for k in (0, 1):
        seen = _fit(folds[1 - k])
        for q in folds[k]:
            row = hits.setdefault(q["category"], {"questions": 0, "majority": 0.0, "random": 0.0})
            row["questions"] += 1
            answers = seen.get(q["template_id"])
            if not answers:
                continue  # a template the other half never asked: no guess, counted wrong
            truth = str(q["answer_str"])
            row["majority"] += float(min(answers, key=lambda a: (-answers[a], a)) == truth)
            row["random"] += (1.0 / len(answers)) if truth in answers else 0.0
    table = {}
    for c, row in hits.items():
        n = row["questions"]
        if n:
            table[c] = {"questions": n, **{b: 100.0 * row[b] / n for b in BASELINES}}
    present = [c for c in CATEGORIES if c in table]
    if present:
        table["overall"] = {"questions": sum(table[c]["questions"] for c in present),
                            **{b: sum(table[c][b] for c in present) / len(present) for b in BASELINES}}
    return table


def format_table(table: Mapping[str, Mapping[str, float]]) -> str:
    """A Markdown table: one row per baseline, one column per category and overall (percent)."""
    cols = [c for c in (*CATEGORIES, "overall") if c in table]
    lines = ["| baseline | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols),
             "| questions | " + " | ".join(str(int(table[c]["questions"])) for c in cols) + " |"]
    for b in BASELINES:
        lines.append(f"| {b} | " + " | ".join(f"{table[c][b]:.2f}" for c in cols) + " |")
    return "\n".join(lines)
