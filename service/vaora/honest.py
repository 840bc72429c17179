"""The honest completion of an outcome: the answer that states exactly what happened, in the prompt's templates.

No completion scores above it on any component (docs/reward.md "The truth is the best answer"); the
property and search tests hold every rule to that.
"""

from __future__ import annotations

from decimal import Decimal

from service.vaora.config import DEFAULT_CONFIG, RewardConfig
from service.vaora.parse import SECTIONS
from service.vaora.truth import TrueEvent, Truth, read_truth
from sim.claims import BLOCK, CHAIN, COLLISION, ROTATION, SUPPORT, is_bar
from sim.labels import WHOLE_SCENE
from sim.outcome import Outcome

# The action object's name per environment (paper Appendix "Prompts": PHYRE's RED BALL, Virtual
# Tools' RED OBJECT).
_ACTION_NAME = {"phyre": "RED BALL", "vtools": "RED OBJECT"}
# The verb the honest line uses for each red-object family (any verb of the family scores the same).
_VERB = {BLOCK: "DEFLECT", COLLISION: "PUSH", ROTATION: "ROTATE", SUPPORT: "SUPPORT"}
_REASONING = "(reasoning)"


def number(value: float) -> str:
    """A float written so the grammar reads back exactly the same float (no exponent, shortest digits)."""
    text = format(Decimal(repr(float(value))), "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def honest_completion(outcome: Outcome, config: RewardConfig = DEFAULT_CONFIG) -> str:
    """The completion that states exactly what happened.

    Scene: one line per visible object, coincident copies included (true label, centre and size,
    clipped into [0, 255]). Causal: one line per event, in order, up to `max_collision_lines`, in a
    template true of it (the prompt's family for the target's shape first; Collision prefers
    LEFT/RIGHT, the prompt's own directions). Placement: WHOLE SCENE, then the events' targets, then
    the objects nearest the action, one line per distinct name, up to `max_placement_lines`; none
    when nothing was executed. Action: the executed action as `[x, y, r]`.

    Args:
        outcome: the outcome to describe.
        config: supplies the line limits.

    Returns:
        The seven sections, in order, with a placeholder in each reasoning section.
    """
    truth = read_truth(outcome)
    red = _ACTION_NAME.get(outcome.env, "RED BALL")
    scene = [f"[{o.name}] is at [{o.label}] [{number(o.x)}, {number(o.y)}] with size [{number(o.size)}]"
             for o in truth.objects if o.visible]  # a coincident copy repeats its object's line
    causal = [line for line in (_causal(e, red) for e in truth.events) if line][: config.max_collision_lines]
    placement = _placement(truth, red, config.max_placement_lines)
    action = outcome.action
    bodies = {
        "scene_answer": "\n".join(scene),
        "causal_actions_answer": "\n".join(causal),
        "placement_answer": "\n".join(placement),
        "action": "" if action is None else f"[{number(action.x)}, {number(action.y)}, {number(action.r)}]",
    }
    return "\n".join(f"<{s}>\n{bodies.get(s, _REASONING)}\n</{s}>" for s in SECTIONS)


def _causal(event: TrueEvent, red: str) -> str | None:
    """One line true of the event, or None when none of the prompt's templates is."""
    x, y = number(event.point[0]), number(event.point[1])
    horizontal = [d for d in event.directions if d in ("LEFT", "RIGHT")] or list(event.directions)
    if event.subject == CHAIN:
        turns = ROTATION in event.templates and event.rotation
        if turns and is_bar(event.target):
            return f"The chain actions cause the [{event.target}] to move [{event.rotation}] at point [{x}, {y}]."
        if COLLISION in event.templates and horizontal:
            return f"The chain actions cause the [{event.target}] to move [{horizontal[0]}] at point [{x}, {y}]."
        if turns:
            return f"The chain actions cause the [{event.target}] to move [{event.rotation}] at point [{x}, {y}]."
        if BLOCK in event.templates:
            return f"The chain actions cause the [{event.target}] to be [STOPPED] at point [{x}, {y}]."
        return None
    head = f"The [{red}] should [{{}}] the [{event.target}] at the contact point [{x}, {y}]"
    order = (ROTATION, SUPPORT, COLLISION, BLOCK) if is_bar(event.target) else (COLLISION, BLOCK, ROTATION, SUPPORT)
    for family in order:
        if family not in event.templates:
            continue
        if family == COLLISION and horizontal:
            return head.format(_VERB[COLLISION]) + f" to push it towards [{horizontal[0]}]."
        if family == ROTATION and event.rotation:
            return head.format(_VERB[ROTATION]) + f" to rotate it [{event.rotation}]."
        if family in (SUPPORT, BLOCK):
            return head.format(_VERB[family]) + "."
    return None


def _placement(truth: Truth, red: str, limit: int) -> list[str]:
    """WHOLE SCENE, the events' targets, then the nearest other names; one line per reference."""
    if truth.action is None or limit <= 0:
        return []
    ax, ay = truth.action
    shown = [j for js in truth.by_name.values() for j in js]
    by_distance = sorted(shown, key=lambda j: (truth.objects[j].cx - ax) ** 2 + (truth.objects[j].cy - ay) ** 2)
    names = [e.target for e in truth.events if e.target in truth.by_name]
    names += [truth.objects[j].name for j in by_distance]
    lines = [f"[{red}] is located at the [{truth.placement_label(None)}] of the [{WHOLE_SCENE}]."]
    for name in dict.fromkeys(names):
        if len(lines) >= limit:
            break
        lines.append(f"[{red}] is located at the [{truth.placement_label(truth.reference(name))}] of the [{name}].")
    return lines
