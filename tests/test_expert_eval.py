"""AUCCESS and Pass@k arithmetic (`expert.eval`), as tables of (input, expected, why)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from expert.cache import INVALID, NOT_SOLVED, SOLVED, UNKNOWN
from expert.eval import MAX_ATTEMPTS, auccess, evaluate_scores, pass_at, solved_at, spearman

W = [math.log(k + 1) - math.log(k) for k in range(1, MAX_ATTEMPTS + 1)]


@pytest.mark.parametrize(("statuses", "expected", "why"), [
    ([SOLVED], 1, "first attempt solves"),
    ([INVALID, INVALID, SOLVED], 1, "invalid attempts are dropped"),
    ([NOT_SOLVED, UNKNOWN, NOT_SOLVED, SOLVED], 3, "unknown candidates are skipped like invalid ones"),
    ([NOT_SOLVED] * 100 + [SOLVED], None, "at most 100 valid attempts"),
    ([NOT_SOLVED] * 99 + [SOLVED], 100, "the 100th valid attempt still counts"),
    ([], None, "no candidates"),
])
def test_solved_at(statuses: list[int], expected: int | None, why: str) -> None:
    assert solved_at(np.array(statuses, dtype=np.int8)) == expected, why


@pytest.mark.parametrize(("attempts", "expected", "why"), [
    ([1, 1], 1.0, "all solved at once"),
    ([None, None], 0.0, "nothing solved"),
    ([1, None], 0.5, "half solved at once"),
    ([2], sum(W[1:]) / sum(W), "solved at attempt 2 loses the k=1 weight"),
    ([100], W[-1] / sum(W), "solved only at the last attempt"),
])
def test_auccess(attempts: list[int | None], expected: float, why: str) -> None:
    assert auccess(attempts) == pytest.approx(expected), why


def test_pass_at() -> None:
    attempts = [1, 3, 5, None]
    assert [pass_at(attempts, k) for k in (1, 3, 5)] == [0.25, 0.5, 0.75]


def test_ranking_reads_attempts_in_score_order() -> None:
    statuses = np.array([[NOT_SOLVED, SOLVED, INVALID], [SOLVED, NOT_SOLVED, NOT_SOLVED]], dtype=np.int8)
    scores = np.array([[0.9, 0.5, 1.0], [0.1, 0.2, 0.3]])
    result = evaluate_scores(scores, statuses)
    assert result.pass_at == {1: 0.0, 3: 1.0, 5: 1.0}  # task 0 at attempt 2, task 1 at attempt 3


def test_spearman_handles_ties() -> None:
    assert spearman(np.array([1, 2, 3, 4.0]), np.array([0, 0, 1, 1.0])) == pytest.approx(0.894, abs=1e-3)
    assert math.isnan(spearman(np.array([1, 2.0]), np.array([0, 0.0])))
