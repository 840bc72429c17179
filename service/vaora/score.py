"""R: score a Reasoning against an Outcome (r_G, r_C, r_P, gate) into a RewardBreakdown."""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from typing import Any

from service.vaora.assign import min_cost_assignment
from service.vaora.breakdown import (
    COINCIDENT,
    DUPLICATE,
    MAX_VERDICTS,
    MATCHED,
    NO_ACTION,
    NO_EVENT,
    NEUTRAL,
    NONEXISTENT,
    OUT_OF_RANGE,
    OVER_LIMIT,
    REPEATED_SECTION,
    UNPARSED,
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
    GROUNDING_NORM,
    SCENE_VALUE_MAX,
    SCENE_VALUE_MIN,
    STRICT_CONTACT_SCALE,
    STRICT_GROUNDING_SCALE,
    RewardConfig,
)
from service.vaora.frozen import maker
from service.vaora.grammar import CHAIN_SUBJECT, ROTATE, VERBS, CollisionClaim, PlacementClaim, SceneClaim
from service.vaora.labels import soft
from service.vaora.parse import Line, Reasoning, parse
from service.vaora.presets import DEFAULT_PRESET, get_preset
from service.vaora.truth import TrueEvent, TrueObject, Truth, index_objects, truth_of
from sim.claims import BLOCK, COLLISION, ROTATION
from sim.labels import WHOLE_SCENE
from sim.outcome import Outcome, SimulationStatus

_verdict = maker(Verdict)  # one per answer line: built through the slots (`service.vaora.frozen`)
# What an earlier copy of an answer section reads as in the details (it is one bad line).
_COPY_TEXT = "an earlier <{}> block (only the last one is read)"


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
    r_g, scene_verdicts = _grounding(reasoning.scene, truth.objects, truth.by_name, truth.copies, config, copies[0],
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
    sections = (scene, collision, placement)
    if all(len(v) <= MAX_VERDICTS for v in sections):
        return Details(scene, collision, placement, action, truncated)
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
    return _clamp(float(p)) if math.isfinite(p) else 0.0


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


def _scene_in_range(c: SceneClaim) -> bool:
    return (SCENE_VALUE_MIN <= c.x <= SCENE_VALUE_MAX and SCENE_VALUE_MIN <= c.y <= SCENE_VALUE_MAX
            and SCENE_VALUE_MIN <= c.size <= SCENE_VALUE_MAX)


def _point_in_range(c: CollisionClaim) -> bool:
    return SCENE_VALUE_MIN <= c.x <= SCENE_VALUE_MAX and SCENE_VALUE_MIN <= c.y <= SCENE_VALUE_MAX


def grounding_score(
    lines: Sequence[Line[SceneClaim]], objects: Sequence[TrueObject], config: RewardConfig = DEFAULT_CONFIG,
    strict: bool = False,
) -> tuple[float, tuple[Verdict, ...]]:
    """r_G of scene lines against a plain list of true objects (any environment's scene lines).

    `TrueObject.group` and `visible` say which objects are coincident copies and which are not
    shown; `truth.index_objects` builds the same index `Truth` holds. Returns (r_G, verdicts).
    """
    by_name, copies = index_objects(objects)
    return _grounding(lines, objects, by_name, copies, config, 0, strict)


def _grounding(
    lines: Sequence[Line[SceneClaim]], objects: Sequence[TrueObject], by_name: dict[str, tuple[int, ...]],
    copies_of: dict[int, tuple[int, ...]], config: RewardConfig = DEFAULT_CONFIG, copies: int = 0,
    strict: bool = False,
) -> tuple[float, tuple[Verdict, ...]]:
    """r_G (paper eq. 3): r_G = max(0, min(1, w_g * sum_i s_i) - w_g p_g * n_bad); range [0, 1].

    s_i = 1/2 soft(label_i, scene_label(x, y))
          + 1/2 max(0, 1 - ||(x_i - x, y_i - y, d_i - size)|| / (256 sqrt 3))
    for a line matched to a scene object of its name, true values clipped into [0, 255]. Among
    same-named objects the first k lines of the name (k = number of such distinct objects) are
    assigned with the least total (x, y, size) distance. Bad lines: the common ones (`bad_lines`: no
    line limit, a number outside [0, 256], a repeated line), `nonexistent` (name not in the scene),
    `duplicate` (more lines of a name than objects of it). A repeat of the line matched to an object
    with coincident copies is `coincident` (neither scored nor bad), once per copy.
    Strict: s_i = soft(label_i, true label) * exp(-distance / STRICT_GROUNDING_SCALE) and
    r_G = max(0, min(1, sum_i s_i / n_objects) - w_g p_g * n_bad).
    """
    reasons = bad_lines(lines, None, _scene_in_range, lambda c: c)
    verdicts: list[Verdict | None] = []
    taken: dict[str, int] = {}  # eligible lines so far, per name
    shared: dict[str, list[int]] = {}  # eligible lines of names that several objects share
    repeats: list[int] = []  # lines repeating an earlier line word for word
    first: dict[SceneClaim, int] = {}
    for k, line in enumerate(lines):
        claim, reason = line.claim, reasons[k]
        if reason is DUPLICATE and copies_of:
            repeats.append(k)
            verdicts.append(None)
            continue
        columns = None if claim is None else by_name.get(claim.name)
        if reason is None and columns is None:
            reason = NONEXISTENT
        elif reason is None and taken.get(claim.name, 0) >= len(columns):  # type: ignore[union-attr, arg-type]
            reason = DUPLICATE
        if reason is not None:
            verdicts.append(_verdict(line.index, line.text, reason, 0.0, None))
            continue
        first.setdefault(claim, k)  # type: ignore[arg-type]
        taken[claim.name] = taken.get(claim.name, 0) + 1  # type: ignore[union-attr]
        if len(columns) == 1:  # type: ignore[arg-type]
            j = columns[0]  # type: ignore[index]
            verdicts.append(_scene_verdict(line, objects[j], j, strict))
        else:
            shared.setdefault(claim.name, []).append(k)  # type: ignore[union-attr]
            verdicts.append(None)
    for name, rows in shared.items():
        columns = by_name[name]
        distances = [[_scene_distance(lines[k].claim, objects[j]) for j in columns]  # type: ignore[arg-type]
                     for k in rows]
        for row, col in enumerate(min_cost_assignment(distances)):
            verdicts[rows[row]] = _scene_verdict(lines[rows[row]], objects[columns[col]], columns[col], strict)
    if repeats:
        spare = {j: list(c) for j, c in copies_of.items()}
        for k in repeats:
            k0 = first.get(lines[k].claim)  # type: ignore[arg-type]
            match = None if k0 is None else verdicts[k0].match  # type: ignore[union-attr]
            left = spare.get(match) if match is not None else None  # type: ignore[arg-type]
            if left:
                verdicts[k] = _verdict(lines[k].index, lines[k].text, COINCIDENT, 0.0, left.pop(0))
            else:
                verdicts[k] = _verdict(lines[k].index, lines[k].text, DUPLICATE, 0.0, None)
    cost = config.w_grounding * config.p_grounding
    if strict:
        n = sum(len(v) for v in by_name.values())
        return _weighted(verdicts, 1.0 / n if n else 0.0, cost, copies, "scene_answer")
    return _weighted(verdicts, config.w_grounding, cost, copies, "scene_answer")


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
        return _weighted(verdicts, 1.0 / n if n else 0.0, cost, copies, "causal_actions_answer")
    return _weighted(verdicts, config.w_collision, cost, copies, "causal_actions_answer")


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
        r_p, out = _weighted(verdicts, 1.0 / n if n else 0.0, cost, copies, "placement_answer")
    else:
        r_p, out = _weighted(verdicts, config.w_placement, cost, copies, "placement_answer")
    return (0.0 if truth.action is None else r_p), out


def _weighted(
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
    return _clamp(min(1.0, weight * total) - cost * bad), out  # type: ignore[return-value]


def _clamp(value: float) -> float:
    return 0.0 if value <= 0.0 else (1.0 if value >= 1.0 else value)


def _scene_verdict(line: Line[SceneClaim], obj: TrueObject, j: int, strict: bool = False) -> Verdict:
    """A matched scene line: s = 1/2 soft(label, scene label) + 1/2 max(0, 1 - distance / (256 sqrt 3));
    strict: s = soft(label, scene label) * exp(-distance / STRICT_GROUNDING_SCALE)."""
    label = soft(line.claim.label, obj.label)  # type: ignore[union-attr]
    distance = _scene_distance(line.claim, obj)  # type: ignore[arg-type]
    if strict:
        return _verdict(line.index, line.text, MATCHED, label * math.exp(-distance / STRICT_GROUNDING_SCALE), j)
    return _verdict(line.index, line.text, MATCHED, 0.5 * label + 0.5 * max(0.0, 1.0 - distance / GROUNDING_NORM), j)


def _scene_distance(claim: SceneClaim, obj: TrueObject) -> float:
    return math.sqrt((claim.x - obj.x) ** 2 + (claim.y - obj.y) ** 2 + (claim.size - obj.size) ** 2)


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
