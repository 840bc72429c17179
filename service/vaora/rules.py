"""The rules every answer section shares: which lines are bad, and how a section's scores compose."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import Any

from service.vaora.breakdown import (
    COINCIDENT,
    DUPLICATE,
    MATCHED,
    OUT_OF_RANGE,
    OVER_LIMIT,
    REPEATED_SECTION,
    UNPARSED,
    Verdict,
)
from service.vaora.parse import Line

# What an earlier copy of an answer section reads as in the details (it is one bad line).
_COPY_TEXT = "an earlier <{}> block (only the last one is read)"


def bad_lines(
    lines: Sequence[Line], limit: int | None, in_range: Callable[[Any], bool], key: Callable[[Any], Hashable],
) -> list[str | None]:
    """The section-independent bad-line rule: why each line is bad, or None when its section judges it.

    In order: `over_limit` (the line's position is past the section's limit), `unparsed`,
    `out_of_range` (a number outside what the section allows) and `duplicate` (its normalised
    content, `key`, repeats an earlier line of the section). Every section scores through this.
    """
    seen: set[Hashable] = set()
    reasons: list[str | None] = []
    for k, line in enumerate(lines):
        claim = line.claim
        if limit is not None and k >= limit:
            reasons.append(OVER_LIMIT)
        elif claim is None:
            reasons.append(UNPARSED)
        elif not in_range(claim):
            reasons.append(OUT_OF_RANGE)
        else:
            content = key(claim)
            reasons.append(DUPLICATE if content in seen else None)
            seen.add(content)
    return reasons


def weighted(
    verdicts: Sequence[Verdict | None], weight: float, cost: float, copies: int, section: str,
) -> tuple[float, tuple[Verdict, ...]]:
    """max(0, min(1, weight * sum(matched scores)) - cost * n_bad) and the verdicts.

    The sum is capped at 1 before the penalties, so a bad line costs `cost` (w * p) even when the
    good lines alone would pass 1. Each earlier copy of the section (`copies`) is one more bad line;
    `coincident` lines are neither.
    """
    total, bad = 0.0, copies
    for v in verdicts:
        reason = v.reason  # type: ignore[union-attr]
        if reason == MATCHED:
            total += v.score  # type: ignore[union-attr]
        elif reason != COINCIDENT:
            bad += 1
    out = tuple(verdicts)
    if copies:
        out += (Verdict(-1, _COPY_TEXT.format(section), REPEATED_SECTION, 0.0, None),) * copies
    return clamp(min(1.0, weight * total) - cost * bad), out  # type: ignore[return-value]


def clamp(value: float) -> float:
    return 0.0 if value <= 0.0 else (1.0 if value >= 1.0 else value)


