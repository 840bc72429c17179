"""phi: a completion's text to a Reasoning (scene, collision and placement claims, action, format)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Generic, TypeVar

from service.vaora import grammar
from service.vaora.config import (
    ACTION_R_MAX,
    ACTION_R_MIN,
    ACTION_XY_MAX,
    ACTION_XY_MIN,
    DEFAULT_CONFIG,
    RewardConfig,
)
from service.vaora.grammar import CollisionClaim, PlacementClaim, SceneClaim

# The output sections in the order the prompt demands: paper Appendix "Prompts", "OUTPUT FORMAT".
SECTIONS = (
    "scene_reasoning",
    "scene_answer",
    "causal_actions_reasoning",
    "causal_actions_answer",
    "placement_reasoning",
    "placement_answer",
    "action",
)
# Tag text (as split out of `<...>`) to (section, is closing tag).
_TAG_NAMES = {**{s: (s, False) for s in SECTIONS}, **{f"/{s}": (s, True) for s in SECTIONS}}
# A tag is `<name>` or `</name>`, no spaces inside; bounded length keeps each attempt O(1).
_TAG = re.compile(r"<(/?[A-Za-z_][A-Za-z0-9_]{0,39})>")
# Characters tolerated between sections besides whitespace: quotes and code fences around the whole
# answer (the paper's Virtual-Tool trace, Appendix "Qualitative Results", ends in a stray `"`).
_STRAY = frozenset(" \t\r\n\f\v\"'`")
# An `<action>` body longer than this is not `[x, y, r]` (paper Appendix "Prompts": "Output ONLY").
MAX_ACTION_CHARS = 200  # paper Appendix "Prompts", <action>
# `[x, y, r]` with single spaces (the body is whitespace-collapsed first); others go to the tokenizer.
_ACTION_FAST = re.compile(r"\[?(-?\d+(?:\.\d+)?) ?, ?(-?\d+(?:\.\d+)?) ?, ?(-?\d+(?:\.\d+)?)\]?\.?")
# Details keep at most this much of a line's text.
MAX_LINE_TEXT = 200  # report size bound, not a rule

C = TypeVar("C", SceneClaim, CollisionClaim, PlacementClaim)


@dataclass(frozen=True, slots=True)
class Line(Generic[C]):
    """One non-blank line of an answer section.

    Attributes:
        index: position among the section's non-blank lines, from 0.
        text: the line as written, stripped, cut to 200 characters.
        claim: what it says, or None when it does not parse.
    """

    index: int
    text: str
    claim: C | None


@dataclass(frozen=True, slots=True)
class Reasoning:
    """phi(r): the symbolic propositions of one completion (paper Sec. 3.2).

    Attributes:
        scene: lines of the last `<scene_answer>` block.
        collisions: lines of the last `<causal_actions_answer>` block.
        placements: lines of the last `<placement_answer>` block.
        action: `[x, y, r]` of the last `<action>` block as written, or None.
        action_error: None when the action parsed and is in range, else `missing`, `unparsed` or
            `out_of_range` (x, y outside [0, 255] or r outside [2, 32]).
        format_ok: every section present once, in order, nothing else around them, input not cut.
        truncated: the completion was longer than `max_completion_chars` and only its tail was read.
    """

    scene: tuple[Line[SceneClaim], ...]
    collisions: tuple[Line[CollisionClaim], ...]
    placements: tuple[Line[PlacementClaim], ...]
    action: tuple[float, float, float] | None
    action_error: str | None
    format_ok: bool
    truncated: bool

    @property
    def failures(self) -> tuple[Line, ...]:
        """Every answer line that did not parse, in section order."""
        return tuple(
            line for lines in (self.scene, self.collisions, self.placements) for line in lines
            if line.claim is None
        )


def parse(completion: str, config: RewardConfig = DEFAULT_CONFIG) -> Reasoning:
    """Parse a completion into a Reasoning. Total: never raises, linear in the (capped) input.

    The text is cut to its last `config.max_completion_chars` characters before any regex; each
    section is read from its last complete `<tag>...</tag>` block.

    Args:
        completion: the model's text.
        config: supplies `max_completion_chars`.

    Returns:
        The Reasoning; lines that do not parse carry `claim=None`.
    """
    text = completion if isinstance(completion, str) else ""
    truncated = len(text) > config.max_completion_chars
    if truncated:
        text = text[-config.max_completion_chars:]
    parts = _TAG.split(text)
    well_formed = _format_ok(parts)
    if well_formed:  # the seven blocks are parts 2, 6, 10, ...
        blocks = {name: parts[4 * k + 2] for k, name in enumerate(SECTIONS)}
    else:
        blocks = _last_blocks(parts)
    action, action_error = _action(blocks.get("action"))
    return Reasoning(
        scene=_lines(blocks.get("scene_answer"), grammar.scene_claim),
        collisions=_lines(blocks.get("causal_actions_answer"), grammar.collision_claim),
        placements=_lines(blocks.get("placement_answer"), grammar.placement_claim),
        action=action,
        action_error=action_error,
        format_ok=not truncated and well_formed,
        truncated=truncated,
    )


def parse_action(completion: str, config: RewardConfig = DEFAULT_CONFIG) -> tuple[float, float, float] | None:
    """The action to simulate: `[x, y, r]` of the last `<action>` block, in image pixels.

    Args:
        completion: the model's text.
        config: supplies `max_completion_chars`.

    Returns:
        (x, y, r) when present, parsable and in range (x, y in [0, 255], r in [2, 32]); otherwise None,
        and the gate p is 0 so there is nothing worth simulating.
    """
    text = completion if isinstance(completion, str) else ""
    parts = _TAG.split(text[-config.max_completion_chars:])
    action, error = _action(_last_blocks(parts, only="action").get("action"))
    return action if error is None else None


def _last_blocks(parts: list[str], only: str | None = None) -> dict[str, str]:
    """Body of each section's last complete block, from `_TAG.split` output (text, tag, text, ...).

    The block is the last close tag and the last open tag before it; the body runs from that open tag
    to the next close tag of the same name (nested repeats yield the innermost body).
    """
    by_name: dict[str, list[tuple[int, bool]]] = {}
    for k in range(1, len(parts), 2):
        known = _TAG_NAMES.get(parts[k]) or _TAG_NAMES.get(parts[k].lower())
        if known is not None and (only is None or known[0] == only):
            by_name.setdefault(known[0], []).append((k, known[1]))
    blocks: dict[str, str] = {}
    for name, found in by_name.items():
        close = len(found) - 1
        while close >= 0 and not found[close][1]:
            close -= 1
        opening = close - 1
        while opening >= 0 and found[opening][1]:
            opening -= 1
        if opening < 0:
            continue
        start, end = found[opening][0], found[opening + 1][0]  # found[opening + 1] is a close tag
        blocks[name] = parts[start + 1] + "".join(
            f"<{parts[i]}>{parts[i + 1]}" for i in range(start + 2, end, 2))
    return blocks


def _format_ok(parts: list[str]) -> bool:
    """Exactly the seven sections, once each, in order, with only whitespace (or stray quotes) between."""
    if len(parts) != 4 * len(SECTIONS) + 1:
        return False
    for k, name in enumerate(SECTIONS):
        if parts[4 * k + 1].lower() != name or parts[4 * k + 3].lower() != "/" + name:
            return False
        if not _STRAY.issuperset(parts[4 * k]):
            return False
    return _STRAY.issuperset(parts[-1])


def _lines(body: str | None, claim_of: object) -> tuple[Line, ...]:
    """Non-blank lines of a block, each parsed by `claim_of` (a grammar function)."""
    if body is None:
        return ()
    out: list[Line] = []
    append = out.append
    for raw in body.splitlines():
        stripped = raw.strip()
        if stripped:
            append(Line(len(out), stripped[:MAX_LINE_TEXT], claim_of(stripped)))  # type: ignore[operator]
    return tuple(out)


def _action(body: str | None) -> tuple[tuple[float, float, float] | None, str | None]:
    """`[x, y, r]` of an `<action>` body and its error code (None when valid)."""
    if body is None:
        return None, "missing"
    if len(body) > MAX_ACTION_CHARS:
        return None, "unparsed"
    m = _ACTION_FAST.fullmatch(" ".join(body.split()))
    values = [float(v) for v in m.groups()] if m is not None else grammar.numbers_only(body)
    if values is None or len(values) != 3:
        return None, "unparsed"
    x, y, r = values
    if not all(math.isfinite(v) for v in values):
        return None, "unparsed"
    in_range = (ACTION_XY_MIN <= x <= ACTION_XY_MAX and ACTION_XY_MIN <= y <= ACTION_XY_MAX
                and ACTION_R_MIN <= r <= ACTION_R_MAX)
    return (x, y, r), None if in_range else "out_of_range"
