"""The RewardBreakdown of one completion: components, per-line verdicts, JSON form."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from service.vaora.config import REWARD_VERSION

# Verdict reasons: docs/reward.md defines each.
MATCHED = "matched"
UNPARSED = "unparsed"
OUT_OF_RANGE = "out_of_range"
NONEXISTENT = "nonexistent"
DUPLICATE = "duplicate"
OVER_LIMIT = "over_limit"
NO_EVENT = "no_event"
WRONG_TARGET = "wrong_target"
WRONG_DIRECTION = "wrong_direction"
NO_ACTION = "no_action"
WRONG_TEMPLATE = "wrong_template"
REPEATED_SECTION = "repeated_section"
# A scene line repeating the line of an object with coincident identical copies, once per copy:
# neither scored nor bad (listing the copies is as true as listing the object once).
COINCIDENT = "coincident"
# Not bad lines: they neither score nor cost.
NEUTRAL = frozenset({MATCHED, COINCIDENT})
# Per-line verdicts kept per section in a breakdown; the rest are counted (`Details.omitted`).
MAX_VERDICTS = 256  # docs/reward.md "Long completions"; an honest 00013 scene has 46 lines


@dataclass(frozen=True, slots=True)
class Verdict:
    """What one answer line earned.

    Attributes:
        index: the line's position among its section's non-blank lines, from 0 (-1: an earlier copy
            of the section, which counts as one bad line).
        text: the line as written (at most 200 characters).
        reason: `matched` or why it is bad (`unparsed`, `nonexistent`, `duplicate`, ...).
        score: the line's score in [0, 1] before weighting; 0 unless matched.
        match: index into `outcome.objects` (scene, placement) or `outcome.events` (collision), or None.
    """

    index: int
    text: str
    reason: str
    score: float
    match: int | None

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"index": self.index, "text": self.text, "reason": self.reason, "score": self.score,
                "match": self.match}


@dataclass(frozen=True, slots=True)
class Details:
    """Per-line verdicts of the three answer sections, and the action's verdict.

    Attributes:
        scene: one verdict per `<scene_answer>` line.
        collision: one verdict per `<causal_actions_answer>` line.
        placement: one verdict per `<placement_answer>` line.
        action: `ok`, `missing`, `unparsed`, `out_of_range` or `invalid` (the simulator rejected it).
        truncated: only the tail of an over-long completion was read.
        n_bad: bad lines (and earlier copies) per section, scene / collision / placement, all counted.
        omitted: verdicts per section left out past the first `MAX_VERDICTS` (they are in `n_bad`).
    """

    scene: tuple[Verdict, ...]
    collision: tuple[Verdict, ...]
    placement: tuple[Verdict, ...]
    action: str
    truncated: bool
    n_bad: tuple[int, int, int] | None = None
    omitted: tuple[int, int, int] = (0, 0, 0)

    def to_dict(self) -> dict[str, Any]:
        """JSON form; `n_bad` counts the lines that are neither `matched` nor `coincident` per section."""
        sections = (self.scene, self.collision, self.placement)
        n_bad = self.n_bad if self.n_bad is not None else tuple(
            sum(v.reason not in NEUTRAL for v in verdicts) for verdicts in sections)
        names = ("scene", "collision", "placement")
        return {
            "scene": [v.to_dict() for v in self.scene],
            "collision": [v.to_dict() for v in self.collision],
            "placement": [v.to_dict() for v in self.placement],
            "action": self.action,
            "truncated": self.truncated,
            "n_bad": dict(zip(names, n_bad, strict=True)),
            "omitted": dict(zip(names, self.omitted, strict=True)),
        }


@dataclass(frozen=True, slots=True)
class RewardBreakdown:
    """Every component of the VAORA reward for one completion (paper Sec. 3.2-3.3).

    `gated` and `grounding` are the preset's two GDPO components; the measured r_G, r_P, r_C and p
    are always reported, whatever the preset.

    Attributes:
        gated: the first GDPO component; `vaora`: p * (1 + r_P + r_C), range [0, 3].
        grounding: the second GDPO component; `vaora`: r_G, range [0, 1].
        placement: r_P; range [0, 1].
        collision: r_C; range [0, 1].
        p_success: the gate p in [0, 1] (the expert's probability; 0 without a valid, executed action).
        success: the simulator solved the task.
        format_ok: every section once, in order, nothing else.
        action: the `<action>` as written, or None.
        score: gated + grounding, for trainers that take one number; range [0, 4].
        details: per-line verdicts.
        reward: the preset that made `gated` and `grounding` (`service.vaora.presets`).
        r_grounding: r_G as measured, whatever the preset.
        reward_version: `REWARD_VERSION` of the rules that produced it.
    """

    gated: float
    grounding: float
    placement: float
    collision: float
    p_success: float
    success: bool
    format_ok: bool
    action: tuple[float, float, float] | None
    score: float
    details: Details
    reward: str = "vaora"
    r_grounding: float = 0.0
    reward_version: str = REWARD_VERSION

    def to_dict(self) -> dict[str, Any]:
        """JSON form, always with the same keys."""
        return {
            "gated": self.gated, "grounding": self.grounding, "placement": self.placement,
            "collision": self.collision, "p_success": self.p_success, "success": self.success,
            "format_ok": self.format_ok, "action": None if self.action is None else list(self.action),
            "score": self.score, "details": self.details.to_dict(), "reward": self.reward,
            "r_grounding": self.r_grounding, "reward_version": self.reward_version,
        }
