"""A caller's outcome scores a completion only when it is the outcome of that completion's own action.

The service simulates the completion's action; a caller who supplies the outcome could pair a
completion with the outcome of another action (or of none). Every preset, `binary` included, then
scores the completion as the service scores one whose action it does not run: against the scene
with nothing executed (no action, no status, no events), so the gate is 0 and only r_G counts.
"""

from __future__ import annotations

from dataclasses import replace

from service.vaora.parse import Reasoning
from sim.outcome import Outcome

# An executed action differs from the written one by the environment's quantisation only: PHYRE
# truncates the ball's centre to whole world pixels and rounds its radius (`sim.phyre.actions`
# map_pixel); Virtual Tools scales the point to its 600-unit world and back.
CENTRE_TOLERANCE = 1.0  # image px, either axis: int() of the world coordinate
RADIUS_TOLERANCE = 0.5  # image px: round() of the radius


def same_action(written: tuple[float, float, float], outcome: Outcome) -> bool:
    """The outcome's executed action is the written `[x, y, r]` (a tool's outcome has r = 0: not compared)."""
    action = outcome.action
    if action is None:
        return False
    x, y, r = written
    return (abs(action.x - x) <= CENTRE_TOLERANCE and abs(action.y - y) <= CENTRE_TOLERANCE
            and (action.r == 0.0 or abs(action.r - r) <= RADIUS_TOLERANCE))


def executed_outcome(reasoning: Reasoning, outcome: Outcome) -> Outcome:
    """The outcome to score a completion against when the caller supplied `outcome`.

    `outcome` itself when it executed the completion's valid action; otherwise the same scene with
    nothing executed, as the service scores a missing, unparsable or out-of-range action.
    """
    if reasoning.action is not None and reasoning.action_error is None and same_action(reasoning.action, outcome):
        return outcome
    if outcome.action is None and outcome.status is None and not outcome.events:
        return outcome
    return replace(outcome, action=None, status=None, invalid_reason=None, steps=0, events=(), placements=(),
                   first_contact_index=None)
