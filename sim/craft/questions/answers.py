"""Answer many stored questions on many simulation records, one result per question (never raising)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from sim.craft.questions.engine import INVALID, ProgramError, answer_str, execute
from sim.craft.questions.record import Record, RecordError


@dataclass(frozen=True, slots=True)
class AnswerResult:
    """Our answer to one question, beside the answer its record carries (if any)."""

    video_index: int
    question_index: int
    category: str
    template_id: str
    expected: str | None  # the question record's `answer_str`
    answer: str | None  # ours, as CRAFT writes `answer_str`; None when `error` says why not
    error: str | None = None

    @property
    def agree(self) -> bool:
        """True when we answered and our answer is the stored one."""
        return self.error is None and self.answer == self.expected

    def to_dict(self) -> dict[str, Any]:
        """The JSON line `vaora craft answer` writes."""
        return {
            "video_index": self.video_index, "question_index": self.question_index,
            "category": self.category, "template_id": self.template_id,
            "answer": self.answer, "expected": self.expected, "agree": self.agree, "error": self.error,
        }


def _records(records: Iterable[Mapping[str, Any]]) -> tuple[dict[int, Record], dict[int, str]]:
    good: dict[int, Record] = {}
    bad: dict[int, str] = {}
    for line in records:
        try:
            rec = Record.from_dict(line)
        except RecordError as exc:
            bad[int(line.get("video_index", -1))] = str(exc)
            continue
        good[rec.video_index] = rec
    return good, bad


def answer_one(question: Mapping[str, Any], record: Record | None, missing: str | None = None) -> AnswerResult:
    """Run one question record's program on its simulation record."""
    expected = question.get("answer_str")
    head = dict(
        video_index=int(question.get("video_index", -1)),
        question_index=int(question.get("question_index", -1)),
        category=str(question.get("category", "")),
        template_id=str(question.get("template_id", "")),
        expected=None if expected is None else str(expected),
    )
    if record is None:
        return AnswerResult(**head, answer=None, error=missing or f"no simulation record for video {head['video_index']}")
    try:
        value = execute(question["program"], record)
    except (ProgramError, RecordError) as exc:
        return AnswerResult(**head, answer=None, error=str(exc))
    except KeyError:
        return AnswerResult(**head, answer=None, error="question has no program")
    if value is INVALID:
        return AnswerResult(**head, answer=answer_str(value), error="the program does not refer on this record")
    return AnswerResult(**head, answer=answer_str(value))


def answer_all(
    records: Iterable[Mapping[str, Any]], questions: Iterable[Mapping[str, Any]]
) -> list[AnswerResult]:
    """One `AnswerResult` per question, in input order; questions meet records by `video_index`.

    `records` are `simulations.jsonl` lines (or ours, shaped alike); a bad record or program is that
    question's `error`, never an exception.
    """
    good, bad = _records(records)
    out = []
    for q in questions:
        vi = int(q.get("video_index", -1))
        out.append(answer_one(q, good.get(vi), bad.get(vi)))
    return out


def agreement(results: Iterable[AnswerResult]) -> dict[str, dict[str, float]]:
    """Per category and overall: questions, agreeing answers, and their share."""
    n: Counter[str] = Counter()
    ok: Counter[str] = Counter()
    for r in results:
        for key in (r.category, "overall"):
            n[key] += 1
            ok[key] += r.agree
    return {k: {"questions": n[k], "agree": ok[k], "rate": ok[k] / n[k]} for k in n}
