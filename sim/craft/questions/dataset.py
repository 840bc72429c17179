"""From simulation records to an evaluation set: questions per video, CRAFT's filters, sampling.

Seeded and resumable: each video's questions come from a generator seeded by (seed, video_index),
so a run that stops and resumes (or runs on another machine) makes the same questions for it.
The paper samples 1,000 questions per category (Appendix "CRAFT VQA"); `evaluation_set` does the same
after CRAFT's balancing.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from sim.craft.questions.filters import balance, post_process, sieve
from sim.craft.questions.generate import generate_for_record
from sim.craft.questions.record import Record
from sim.craft.questions.reference import CATEGORIES, QuestionFiles

PER_CATEGORY = 1000  # paper Appendix "CRAFT VQA": "we randomly sample 1,000 questions from each question type"
_QUESTIONS_STREAM = 1  # seeds: np.random.default_rng([seed, stream, video_index])
_BALANCE_STREAM, _SAMPLE_STREAM = 2, 3


def task_id(question: Mapping[str, Any]) -> str:
    """A question's id: `<video_index>:<question_index>`."""
    return f"{question['video_index']}:{question['question_index']}"


def video_questions(
    record: Record, files: QuestionFiles, seed: int, perturbed: Sequence[Record] = (),
) -> list[dict]:
    """One video's questions after CRAFT's sieve (when perturbed runs are given) and post-process."""
    rng = np.random.default_rng([seed, _QUESTIONS_STREAM, record.video_index])
    made = generate_for_record(record, files, rng)
    if perturbed:
        made = sieve(made, record, perturbed)
    return post_process(made, record)


def evaluation_set(
    questions: Sequence[Mapping[str, Any]], seed: int, per_category: int = PER_CATEGORY, balanced: bool = True,
) -> list[dict]:
    """CRAFT's balancing (optional), then up to `per_category` questions of each category, with an `id`.

    The survivors keep the input order (video, then question index).
    """
    pool = balance(questions, np.random.default_rng([seed, _BALANCE_STREAM])) if balanced else list(questions)
    by_category: dict[str, list[int]] = defaultdict(list)
    for i, q in enumerate(pool):
        by_category[q["category"]].append(i)
    rng = np.random.default_rng([seed, _SAMPLE_STREAM])
    chosen: set[int] = set()
    for category in CATEGORIES:
        idx = by_category.get(category, [])
        if len(idx) > per_category:
            idx = [idx[int(k)] for k in rng.choice(len(idx), size=per_category, replace=False)]
        chosen.update(idx)
    return [{"id": task_id(q), **q} for i, q in enumerate(pool) if i in chosen]


def summary(questions: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Counts per category and the answer distribution per category."""
    per: dict[str, Counter[str]] = defaultdict(Counter)
    for q in questions:
        per[q["category"]][str(q["answer_str"])] += 1
    return {c: {"questions": sum(per[c].values()), "answers": dict(per[c].most_common())}
            for c in CATEGORIES if c in per}
