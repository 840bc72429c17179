"""Which of the prompt's causal templates truthfully describe an event, read from the motion.

The prompt (paper Appendix "Prompts", `<causal_actions_answer>`) has four red-object template
families and three chain ones. An event lists the families that are true of it (`templates`) and
the directions a Collision / chain move may name (`directions`); a claim is true when its family is
listed and its direction or rotation agrees. Every threshold is in image units (pixels, y down).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# The template families and their verbs, as the prompt lists them (paper Appendix "Prompts").
BLOCK, COLLISION, ROTATION, SUPPORT = "block", "collision", "rotation", "support"
TEMPLATE_VERBS: dict[str, tuple[str, ...]] = {
    BLOCK: ("DEFLECT", "BLOCK", "STOP"),
    COLLISION: ("DEFLECTED", "COLLIDE WITH", "BLOCKED", "STOPPED", "PUSH", "STRIKE", "HIT"),
    ROTATION: ("TILT", "ROTATE", "SPIN"),
    SUPPORT: ("SUPPORT",),
}
# Chain templates on the green object: move [DIR] (Collision), be [STOPPED|...] (Block), move [ROT].
CHAIN_VERBS: dict[str, tuple[str, ...]] = {
    COLLISION: ("MOVE",),
    BLOCK: ("BE STOPPED", "BE DEFLECTED", "BE BLOCKED"),
    ROTATION: ("MOVE",),
}
ACTION, CHAIN = "ACTION", "CHAIN"
# A body moving slower than this (image px/s) is at rest and has no direction. 3 px/s is the chain
# detector's jerk threshold (0.5 m/s in PHYRE, `sim/phyre/world.py` CHAIN_JERK): one scale for
# "something changed" and "it moves"; over the 1 s a viewer watches, 3 px is the smallest shift
# the 256-px image shows as movement.
MOTION_MIN = 3.0
# A direction is true of a motion when the motion's component along it is at least this share of
# its speed: within 60 degrees of the direction (cos 60 = 0.5). A motion at 45 degrees is truly both
# RIGHT and DOWN; a fall with a slight drift is DOWN only.
DIRECTION_SHARE = 0.5
# Below this spin (rad/s) a body does not turn: 0.1 rad/s turns it 5.7 degrees a second, about
# 6 px at the end of a full-width bar, the least a viewer can see (same constant as the events').
ROTATION_MIN = 0.1
# Static bodies of PHYRE by colour: "Static objects: BLACK and PURPLE are immovable" (paper
# Appendix "Prompts", PHYRE). Used only when a caller's outcome does not say.
STATIC_COLOURS = frozenset({"BLACK", "PURPLE"})
_BAR_SHAPES = frozenset({"BAR"})  # the prompt's Rotation and Support templates are "for * BAR"


def is_bar(name: str) -> bool:
    """The prompt's Rotation/Support templates are for bars; Collision/Block for balls and jars."""
    words = name.upper().split()
    return bool(words) and words[-1] in _BAR_SHAPES


def static_by_name(env: str, name: str) -> bool | None:
    """Whether a named body is static when the outcome does not say: PHYRE's colour rule, else unknown."""
    if env != "phyre":
        return None
    words = name.upper().split()
    return bool(words) and words[0] in STATIC_COLOURS


def directions(motion: tuple[float, float] | None) -> tuple[str, ...]:
    """The directions (LEFT/RIGHT/UP/DOWN, image frame, y down) true of a motion; () at rest."""
    if motion is None:
        return ()
    dx, dy = motion
    speed = math.hypot(dx, dy)
    if not math.isfinite(speed) or speed < MOTION_MIN:
        return ()
    out = []
    if abs(dx) >= DIRECTION_SHARE * speed:
        out.append("RIGHT" if dx > 0 else "LEFT")
    if abs(dy) >= DIRECTION_SHARE * speed:
        out.append("DOWN" if dy > 0 else "UP")
    return tuple(out)


def dominant(motion: tuple[float, float] | None) -> str | None:
    """The one direction nearest a motion (its dominant axis), or None at rest."""
    if motion is None or math.hypot(*motion) < MOTION_MIN:
        return None
    dx, dy = motion
    if abs(dx) >= abs(dy):
        return "RIGHT" if dx > 0 else "LEFT"
    return "DOWN" if dy > 0 else "UP"


def rotation(spin: float) -> str | None:
    """CLOCKWISE / COUNTER-CLOCKWISE of a world angular velocity (y-up world, CCW > 0), None below ROTATION_MIN."""
    if not abs(spin) >= ROTATION_MIN:
        return None
    return "COUNTER-CLOCKWISE" if spin > 0 else "CLOCKWISE"


def templates(
    subject: str, target: str, static: bool | None, dirs: Sequence[str], turn: str | None,
) -> tuple[str, ...]:
    """The template families true of an event; never empty (every event can be told truthfully).

    ACTION on a static target: Block only (the red object is stopped or deflected by it; the target
    itself does not move, so no push direction, rotation or support is true). ACTION on a dynamic
    target: Collision when it moves (`dirs`; a bar too: the prompt lists Collision for balls and
    jars, and "push it towards [DIR]" is what a bar that slides or drops without turning does),
    Rotation when a bar turns (`turn`), Support when the contact pushes a bar UP (the red object
    holds it up), and Block when the target does not move at all (the red object is stopped by it,
    as by a static body). CHAIN: Collision when the green object moves (`dirs`, a green bar too),
    Rotation for a green bar that turns, Block when the change of motion leaves it at rest.

    Args:
        subject: ACTION or CHAIN.
        target: the target's name (its last word is the shape).
        static: the target is a static body (None: unknown, taken as dynamic).
        dirs: the directions true of the target's motion (`directions`).
        turn: the target's rotation sense, or None.

    Returns:
        The true families, in the prompt's order (block, collision, rotation, support).
    """
    bar = is_bar(target)
    if subject == ACTION and static:
        return (BLOCK,)
    out = []
    if dirs:
        out.append(COLLISION)
    if bar and turn is not None:
        out.append(ROTATION)
    if subject == ACTION and bar and "UP" in dirs:
        out.append(SUPPORT)
    if not out:  # nothing moves or turns: the red object, or the chain, is stopped by it
        out.append(BLOCK)
    return tuple(out)


def verbs(subject: str, families: Sequence[str]) -> tuple[str, ...]:
    """The prompt's verbs of the given families (synonyms within a family), for reports."""
    table = TEMPLATE_VERBS if subject == ACTION else CHAIN_VERBS
    return tuple(dict.fromkeys(v for f in families for v in table.get(f, ())))
