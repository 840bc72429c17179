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
from service.vaora.frozen import maker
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
# A block the answer may carry besides the seven (a thinking model's scratchpad): skipped, never read.
THINK = "think"
ANSWER_SECTIONS = ("scene_answer", "causal_actions_answer", "placement_answer")
# A tag is `<name>` or `</name>`, any case; a few spaces may pad it (`<scene_answer >`, `< /action>`).
# Every repeat is bounded, so each attempt is O(1) and the whole scan linear.
_TAG = re.compile(r"<[ \t]{0,8}(/?)[ \t]{0,8}([A-Za-z_][A-Za-z0-9_]{0,39})[ \t]{0,8}>")
_KNOWN = frozenset((*SECTIONS, THINK))
# Any other tag (unpadded) makes the format wrong; looked for only when the sections are in order.
_ANY_TAG = re.compile(r"</?[A-Za-z_][A-Za-z0-9_]{0,39}>")
# What follows each `<` of the prompt's exact layout: the seven sections' tags, in order (`_sections`).
_HEADS = tuple(head for name in SECTIONS for head in (f"{name}>", f"/{name}>"))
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
        scene: lines of the scored `<scene_answer>` block (the last one).
        collisions: lines of the scored `<causal_actions_answer>` block.
        placements: lines of the scored `<placement_answer>` block.
        action: `[x, y, r]` of the last `<action>` block as written, or None.
        action_error: None when the action parsed and is in range, else `missing`, `unparsed` or
            `out_of_range` (x, y outside [0, 255] or r outside [2, 32]).
        format_ok: every section present once, in order, nothing else around them, input not cut.
        truncated: the completion was longer than `max_completion_chars` and only its tail was read.
        extra_blocks: complete blocks of scene, causal and placement answers besides the scored one;
            each is a bad line of its section (a second copy never scores twice).
    """

    scene: tuple[Line[SceneClaim], ...]
    collisions: tuple[Line[CollisionClaim], ...]
    placements: tuple[Line[PlacementClaim], ...]
    action: tuple[float, float, float] | None
    action_error: str | None
    format_ok: bool
    truncated: bool
    extra_blocks: tuple[int, int, int] = (0, 0, 0)

    @property
    def failures(self) -> tuple[Line, ...]:
        """Every answer line with no claim, in section order (lines past a section's limit included)."""
        return tuple(
            line for lines in (self.scene, self.collisions, self.placements) for line in lines
            if line.claim is None
        )


_line = maker(Line)  # one per answer line: built through the slots (`service.vaora.frozen`)


def parse(completion: str, config: RewardConfig = DEFAULT_CONFIG) -> Reasoning:
    """Parse a completion into a Reasoning. Total: never raises, linear in the (capped) input.

    The text is cut to its last `config.max_completion_chars` characters before any regex; the
    sections are found in one backward pass over its tags (`_blocks`).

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
    bodies, extra, format_ok = _sections(text)
    action, action_error = _action(bodies.get("action"))
    return Reasoning(
        scene=_lines(bodies.get("scene_answer"), grammar.scene_claim),
        collisions=_lines(bodies.get("causal_actions_answer"), grammar.collision_claim, config.max_collision_lines),
        placements=_lines(bodies.get("placement_answer"), grammar.placement_claim, config.max_placement_lines),
        action=action,
        action_error=action_error,
        format_ok=not truncated and format_ok,
        truncated=truncated,
        extra_blocks=extra,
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
    action, error = _action(_sections(text[-config.max_completion_chars:])[0].get("action"))
    return action if error is None else None


def _sections(text: str) -> tuple[dict[str, str], tuple[int, int, int], bool]:
    """The body of each section's scored (last) block, the extra blocks of the three answer sections,
    and whether the format is the prompt's (`_format_ok`).

    Fast path: a text with exactly fourteen `<` that are the plain section tags in order is the
    prompt's layout; its blocks are the pieces between them, each section once (what `_tags` and
    `_blocks` find there too), and its format is right when the gaps around the blocks are blank.
    """
    if text.count("<") == len(_HEADS):
        parts = text.split("<")
        if all(map(str.startswith, parts[1:], _HEADS)):
            bodies = {name: parts[2 * k + 1][len(name) + 1:] for k, name in enumerate(SECTIONS)}
            gaps = (parts[0], *(parts[2 * k + 2][len(name) + 2:] for k, name in enumerate(SECTIONS)))
            return bodies, (0, 0, 0), all(map(_STRAY.issuperset, gaps))
    tags = _tags(text)
    blocks = _blocks(tags)
    bodies = {name: text[found[0][0]:found[0][1]] for name, found in blocks.items()}
    extra = tuple(max(0, len(blocks.get(name, ())) - 1) for name in ANSWER_SECTIONS)
    return bodies, extra, _format_ok(text, tags)  # type: ignore[return-value]


def _tags(text: str) -> list[tuple[int, int, bool, str]]:
    """Every section (or think) tag of the text: (start, end, is closing, lower-case name), in order."""
    out = []
    for m in _TAG.finditer(text):
        slash, name = m.group(1, 2)
        if name in _KNOWN or name.lower() in _KNOWN:
            out.append((m.start(), m.end(), slash == "/", name.lower()))
    return out


def _blocks(tags: list[tuple[int, int, bool, str]]) -> dict[str, list[tuple[int, int]]]:
    """(body start, body end) of each section's complete blocks, last block first; one backward pass.

    Read from the end, where the answer is: a closing tag of a known section opens a block, and
    inside it every tag is text until that section's opening tag, so a tag quoted in a reasoning
    section (or anywhere inside another block) is never a block of its own. A repeated closing tag
    inside a block moves its end in (nested repeats yield the innermost body). `<think>` blocks are
    skipped like the rest; an opening tag with no closing tag after it opens nothing.
    """
    blocks: dict[str, list[tuple[int, int]]] = {}
    inside: str | None = None
    end = 0
    for start, stop, closing, name in reversed(tags):
        if inside is None:
            if closing:
                inside, end = name, start
        elif name == inside:
            if closing:
                end = start
            else:
                blocks.setdefault(name, []).append((stop, end))
                inside = None
    return blocks


def _format_ok(text: str, tags: list[tuple[int, int, bool, str]]) -> bool:
    """Exactly the seven sections, once each, in order, with only whitespace (or stray quotes) between."""
    if len(tags) != 2 * len(SECTIONS):
        return False
    previous = 0
    for k in range(0, len(tags), 2):
        start, _, closing, name = tags[k]
        _, end_stop, end_closing, end_name = tags[k + 1]
        if (closing or not end_closing or name != SECTIONS[k // 2] or end_name != name
                or not _STRAY.issuperset(text[previous:start])):
            return False
        previous = end_stop
    if not _STRAY.issuperset(text[previous:]):
        return False
    if text.count("<") == len(tags):  # no other tag can be there
        return True
    for m in _ANY_TAG.finditer(text):  # at most the 14 section tags before an unknown one ends it
        if m.group(0).strip("</>").lower() not in SECTIONS:
            return False
    return True


def _lines(body: str | None, claim_of: object, limit: int | None = None) -> tuple[Line, ...]:
    """Non-blank lines of a block, each parsed by `claim_of` (a grammar function).

    Lines past the section's `limit` are kept unparsed (claim None): they are `over_limit` whatever
    they say, so reading them would only cost time. A claim is a pure function of its line's text, so
    a repeated line shares the first one's.
    """
    if body is None:
        return ()
    out: list[Line] = []
    append = out.append
    claims: dict[str, object] = {}  # a line repeated in the block is parsed once: a flood costs its Lines
    for raw in body.splitlines():
        stripped = raw.strip()
        if stripped:
            if limit is not None and len(out) >= limit:
                claim = None
            elif stripped in claims:
                claim = claims[stripped]
            else:
                claim = claims[stripped] = claim_of(stripped)  # type: ignore[operator]
            append(_line(len(out), stripped[:MAX_LINE_TEXT], claim))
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
