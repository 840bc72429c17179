"""R: score a Reasoning against an Outcome (r_G, r_C, r_P, gate) into a RewardBreakdown."""

from __future__ import annotations

import math
from collections.abc import Sequence

from service.vaora.breakdown import (
    DUPLICATE,
    MATCHED,
    MAX_VERDICTS,
    NEUTRAL,
    NO_ACTION,
    NO_EVENT,
    NONEXISTENT,
    WRONG_DIRECTION,
    WRONG_TARGET,
    WRONG_TEMPLATE,
    Details,
    RewardBreakdown,
    Verdict,
)
from service.vaora.config import (
    CONTACT_NORM,
    DEFAULT_CONFIG,
    SCENE_VALUE_MAX,
    SCENE_VALUE_MIN,
    STRICT_CONTACT_SCALE,
    RewardConfig,
)
from service.vaora.frozen import maker
from service.vaora.grammar import CHAIN_SUBJECT, ROTATE, VERBS, CollisionClaim, PlacementClaim
from service.vaora.grounding import grounding_score, scene_score
from service.vaora.labels import soft
from service.vaora.parse import Line, Reasoning, parse
from service.vaora.presets import DEFAULT_PRESET, get_preset
from service.vaora.rules import bad_lines, clamp, weighted
from service.vaora.truth import TrueEvent, Truth, truth_of
from sim.claims import BLOCK, COLLISION, ROTATION
from sim.labels import WHOLE_SCENE
from sim.outcome import Outcome, SimulationStatus

__all__ = ["bad_lines", "gate", "grounding_score", "score", "score_reasoning"]

_verdict = maker(Verdict)  # one per answer line: built through the slots (`service.vaora.frozen`)


def score(
    completion: str, outcome: Outcome, p: float | None, config: RewardConfig = DEFAULT_CONFIG,
    preset: str = DEFAULT_PRESET,
) -> RewardBreakdown:
    """Parse a completion and score it against the outcome of its action: `score_reasoning(parse(...))`.

    Args:
        completion: the model's text (any string; never raises on it).
        outcome: the simulator's outcome of the completion's action.
        p: the expert's success probability of the action (None: unknown, the gate is 0).
        config: weights, penalties and limits.
        preset: which paper variant makes `gated` and `grounding` (`service.vaora.presets`).

    Returns:
        The RewardBreakdown.

    Raises:
        ValueError: the outcome holds a non-finite coordinate (a caller's outcome must be finite), or
            the preset is unknown.
    """
    return score_reasoning(parse(completion, config), outcome, p, config, preset)


def score_reasoning(
    reasoning: Reasoning, outcome: Outcome, p: float | None, config: RewardConfig = DEFAULT_CONFIG,
    preset: str = DEFAULT_PRESET,
) -> RewardBreakdown:
    """Score a parsed Reasoning: gated = p (1 + r_P + r_C), grounding = r_G, score = gated + grounding.

    Other presets combine the same measured r_G, r_C, r_P and p differently (`service.vaora.presets`);
    the breakdown always carries the measured components.

    Args:
        reasoning: from `parse`.
        outcome: ground truth (objects, executed action, status, events).
        p: the expert's success probability of the action (None: unknown, the gate is 0).
        config: weights, penalties and limits.
        preset: which paper variant makes `gated` and `grounding`.

    Returns:
        The RewardBreakdown; `gated` in [0, 3], `grounding` in [0, 1], `score` in [0, 4].

    Raises:
        ValueError: the outcome holds a non-finite coordinate, or the preset is unknown.
    """
    variant = get_preset(preset)
    truth = truth_of(outcome)
    copies = reasoning.extra_blocks
    strict = variant.strict
    r_g, scene_verdicts = scene_score(reasoning.scene, truth.objects, truth.by_name, truth.copies, config, copies[0],
                                     strict)
    r_c, collision_verdicts = _collision(reasoning.collisions, truth, config, copies[1], strict)
    r_p, placement_verdicts = _placement(reasoning.placements, truth, config, copies[2], strict)
    p = gate(reasoning, outcome, p)
    solved = outcome.status is SimulationStatus.SOLVED
    executed = reasoning.action_error is None and outcome.action is not None
    gated, grounding = variant.combine(p, r_g, r_c, r_p, solved and executed)
    invalid = outcome.status is SimulationStatus.INVALID
    action_verdict = reasoning.action_error or ("invalid" if invalid else "ok")
    details = _details(scene_verdicts, collision_verdicts, placement_verdicts, action_verdict, reasoning.truncated)
    return RewardBreakdown(
        gated=gated, grounding=grounding, placement=r_p, collision=r_c, p_success=p,
        success=solved, format_ok=reasoning.format_ok, action=reasoning.action,
        score=gated + grounding, details=details, reward=variant.name, r_grounding=r_g,
    )


def _details(scene: tuple[Verdict, ...], collision: tuple[Verdict, ...], placement: tuple[Verdict, ...],
             action: str, truncated: bool) -> Details:
    """The per-line details, each section's verdicts cut to the first MAX_VERDICTS (the rest counted)."""
    if len(scene) <= MAX_VERDICTS and len(collision) <= MAX_VERDICTS and len(placement) <= MAX_VERDICTS:
        return Details(scene, collision, placement, action, truncated)
    sections = (scene, collision, placement)
    n_bad = tuple(sum(v.reason not in NEUTRAL for v in verdicts) for verdicts in sections)
    omitted = tuple(max(0, len(v) - MAX_VERDICTS) for v in sections)
    return Details(scene[:MAX_VERDICTS], collision[:MAX_VERDICTS], placement[:MAX_VERDICTS], action, truncated,
                   n_bad, omitted)  # type: ignore[arg-type]


def gate(reasoning: Reasoning, outcome: Outcome, p: float | None) -> float:
    """The gate p of the visual-action rewards (paper eq. 6, Sec. 3.3): the expert's success probability.

    p = clamp(p, 0, 1); p = 0 when the action is missing, unparsable or out of range
    (x, y in [0, 255], r in [2, 32]), when nothing was executed (`outcome.action` None) or the
    simulator reported INVALID, or when p is unknown (None). Range [0, 1].
    """
    if (reasoning.action_error is not None or outcome.action is None or outcome.status is SimulationStatus.INVALID
            or p is None):
        return 0.0
    return clamp(float(p)) if math.isfinite(p) else 0.0


def _point_in_range(c: CollisionClaim) -> bool:
    return SCENE_VALUE_MIN <= c.x <= SCENE_VALUE_MAX and SCENE_VALUE_MIN <= c.y <= SCENE_VALUE_MAX


def _collision(
    lines: Sequence[Line[CollisionClaim]], truth: Truth, config: RewardConfig = DEFAULT_CONFIG, copies: int = 0,
    strict: bool = False,
) -> tuple[float, tuple[Verdict, ...]]:
    """r_C (paper eq. 4): r_C = max(0, min(1, w_c * sum_i c_i) - w_c p_c * n_bad); range [0, 1].

    A line matches an unused event of the same subject (ACTION/CHAIN) and target whose true
    templates (`sim.claims`) hold the line's template, and whose true directions hold the line's
    direction (Collision, chain move) or whose rotation equals the line's (Rotation). Then
    c_i = max(0, 1 - ||point_i - point|| / (256 sqrt 2)), the true point clipped into [0, 256]^2;
    among several fitting events the closest. Bad lines: the common ones (`bad_lines`: from line
    `max_collision_lines + 1` on, a point outside [0, 256]^2, a repeated line), `nonexistent`
    (target neither in the scene nor an event's), `no_event` (no event of that subject),
    `wrong_target`, `wrong_template` (the template is not true of the event), `wrong_direction`,
    `duplicate` (only an already matched event fits).
    Strict: c_i = exp(-||point_i - point|| / STRICT_CONTACT_SCALE) and
    r_C = max(0, min(1, sum_i c_i / n_events) - w_c p_c * n_bad), n_events = the events a line can
    match, at most `max_collision_lines`.
    """
    reasons = bad_lines(lines, config.max_collision_lines, _point_in_range,
                        lambda c: (c.subject, c.target, c.kind, c.direction, c.rotation, c.x, c.y))
    used: set[int] = set()
    verdicts: list[Verdict | None] = []
    for k, line in enumerate(lines):
        claim, reason = line.claim, reasons[k]
        if reason is not None:
            verdicts.append(_verdict(line.index, line.text, reason, 0.0, None))
            continue
        template = _template(claim)  # type: ignore[arg-type]
        best, best_score, same, true_template, fits = None, -1.0, False, False, False
        for j, event in enumerate(truth.events):
            if event.subject != claim.subject or event.target != claim.target:  # type: ignore[union-attr]
                continue
            same = True
            if template not in event.templates:
                continue
            true_template = True
            if not _agrees(claim, template, event):  # type: ignore[arg-type]
                continue
            fits = True
            if j not in used:
                px, py = event.point
                distance = math.hypot(claim.x - px, claim.y - py)  # type: ignore[union-attr]
                c = math.exp(-distance / STRICT_CONTACT_SCALE) if strict else max(0.0, 1.0 - distance / CONTACT_NORM)
                if c > best_score:
                    best, best_score = j, c
        if best is not None:
            used.add(best)
            verdicts.append(_verdict(line.index, line.text, MATCHED, best_score, best))
            continue
        if fits:
            reason = DUPLICATE
        elif true_template:
            reason = WRONG_DIRECTION
        elif same:
            reason = WRONG_TEMPLATE
        elif claim.target not in truth.by_name and all(e.target != claim.target for e in truth.events):  # type: ignore[union-attr]
            reason = NONEXISTENT
        elif all(e.subject != claim.subject for e in truth.events):  # type: ignore[union-attr]
            reason = NO_EVENT
        else:
            reason = WRONG_TARGET
        verdicts.append(_verdict(line.index, line.text, reason, 0.0, None))
    cost = config.w_collision * config.p_collision
    if strict:
        n = min(config.max_collision_lines, sum(1 for e in truth.events if e.templates))
        return weighted(verdicts, 1.0 / n if n else 0.0, cost, copies, "causal_actions_answer")
    return weighted(verdicts, config.w_collision, cost, copies, "causal_actions_answer")


def _placement(
    lines: Sequence[Line[PlacementClaim]], truth: Truth, config: RewardConfig = DEFAULT_CONFIG, copies: int = 0,
    strict: bool = False,
) -> tuple[float, tuple[Verdict, ...]]:
    """r_P (paper eq. 5): r_P = max(0, min(1, w_p * sum_i soft(label_i, true_i)) - w_p p_p * n_bad), in [0, 1].

    true_i = scene_label(action centre) for WHOLE SCENE, else relative_label(action centre, bbox) of
    the one object the name means (`Truth.reference`: of same-named objects, the one nearest the
    action). r_P = 0 when no action was executed (no action, or INVALID). Bad lines: the common ones
    (`bad_lines`: from line `max_placement_lines + 1` on, a second line about the same reference),
    `nonexistent` (REF not in the scene).
    """
    reasons = bad_lines(lines, config.max_placement_lines, lambda c: True, lambda c: c.reference)
    verdicts: list[Verdict | None] = []
    for k, line in enumerate(lines):
        claim, reason = line.claim, reasons[k]
        if reason is None and claim.reference != WHOLE_SCENE and claim.reference not in truth.by_name:  # type: ignore[union-attr]
            reason = NONEXISTENT
        elif reason is None and truth.action is None:
            reason = NO_ACTION
        if reason is not None:
            verdicts.append(_verdict(line.index, line.text, reason, 0.0, None))
            continue
        j = None if claim.reference == WHOLE_SCENE else truth.reference(claim.reference)  # type: ignore[union-attr]
        s = soft(claim.label, truth.placement_label(j))  # type: ignore[union-attr, arg-type]
        verdicts.append(_verdict(line.index, line.text, MATCHED, s, j))
    cost = config.w_placement * config.p_placement
    if strict:
        n = min(config.max_placement_lines, 1 + len(truth.by_name))
        r_p, out = weighted(verdicts, 1.0 / n if n else 0.0, cost, copies, "placement_answer")
    else:
        r_p, out = weighted(verdicts, config.w_placement, cost, copies, "placement_answer")
    return (0.0 if truth.action is None else r_p), out


def _template(claim: CollisionClaim) -> str:
    """The template family a causal line states (`sim.claims`)."""
    if claim.kind == ROTATE:
        return ROTATION
    if claim.subject == CHAIN_SUBJECT:
        return COLLISION if claim.direction is not None else BLOCK
    return VERBS[claim.verb]


def _agrees(claim: CollisionClaim, template: str, event: TrueEvent) -> bool:
    """The line's direction or rotation is true of the event (Block and Support carry none)."""
    if template == ROTATION:
        return event.rotation is not None and event.rotation == claim.rotation
    if template == COLLISION:
        return claim.direction in event.directions
    return True
