"""The `accuracy` job: the paper's CRAFT VQA table (accuracy per category and overall) for scored answers.

Input lines are `vaora-client score` output for `env: "craft"` (the breakdown's `answer_correct`), or
any line with `correct` (0/1 or true/false); the category is the line's `category`, else the
service's (`GET /tasks?env=craft&split=<category>`). Overall is the mean of the five categories, as
the paper's Table "CRAFT VQA" computes it (38.34 = the mean of 26.60, 41.70, 40.70, 42.00, 40.70);
`pooled` is the share over all questions.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["CATEGORIES", "AccuracyRow", "accuracy_table", "correct_of", "format_accuracy"]

# CRAFT's question categories and the paper's column names (Table "CRAFT VQA": "Causal" is cause).
CATEGORIES = ("descriptive", "counterfactual", "enable", "cause", "prevent")
COLUMNS = {"descriptive": "Descriptive", "counterfactual": "Counterfactual", "enable": "Enable",
           "cause": "Causal", "prevent": "Prevent"}


@dataclass(frozen=True, slots=True)
class AccuracyRow:
    """One category's (or the overall) accuracy in percent."""

    name: str
    questions: int
    correct: int
    accuracy: float


def correct_of(line: Mapping[str, Any]) -> bool | None:
    """Whether a line's answer was right: `correct`, else the breakdown's `answer_correct`; None if neither."""
    value = line.get("correct")
    if value is None and isinstance(line.get("reward"), Mapping):
        value = line["reward"].get("answer_correct")
    if value is None or isinstance(value, str):
        return None
    return bool(value)


def accuracy_table(lines: Iterable[Mapping[str, Any]], categories: Mapping[str, str] | None = None) -> list[AccuracyRow]:
    """Rows per category (CRAFT's order, those present) plus `overall` (mean) and `pooled`.

    `categories` maps task ids to categories for lines without one. A line whose correctness or
    category is unknown (an error line) is skipped; the caller reports how many.

    Raises:
        ValueError: no line could be counted.
    """
    n = dict.fromkeys(CATEGORIES, 0)
    ok = dict.fromkeys(CATEGORIES, 0)
    for line in lines:
        category = line.get("category") or (categories or {}).get(str(line.get("task_id")))
        right = correct_of(line)
        if category not in n or right is None:
            continue
        n[category] += 1
        ok[category] += right
    rows = [AccuracyRow(c, n[c], ok[c], 100.0 * ok[c] / n[c]) for c in CATEGORIES if n[c]]
    if not rows:
        raise ValueError("accuracy: no line has a category and a correct/answer_correct value")
    total, right = sum(r.questions for r in rows), sum(r.correct for r in rows)
    rows.append(AccuracyRow("overall", total, right, sum(r.accuracy for r in rows) / len(rows)))
    rows.append(AccuracyRow("pooled", total, right, 100.0 * right / total))
    return rows


def format_accuracy(rows: Sequence[AccuracyRow], method: str = "model") -> str:
    """The paper's table layout: Method | Descriptive | Counterfactual | Enable | Causal | Prevent | Overall."""
    by = {r.name: r for r in rows}
    names = [c for c in CATEGORIES if c in by] + ["overall"]
    head = "| Method | " + " | ".join(COLUMNS.get(c, "Overall") for c in names) + " |"
    rule = "|---|" + "---:|" * len(names)
    body = f"| {method} | " + " | ".join(f"{by[c].accuracy:.2f}" for c in names) + " |"
    counts = "| questions | " + " | ".join(str(by[c].questions) for c in names) + " |"
    return "\n".join((head, rule, body, counts, f"pooled over all questions: {by['pooled'].accuracy:.2f}"))
