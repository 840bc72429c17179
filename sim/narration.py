"""Multi-turn feedback: what an attempt did, in the prompt's own vocabulary, and its key frames.

Pure functions of a Replay (and the turn's breakdown): the same attempt always gives the same text.
The text states only what this attempt's rollout showed — its first collision, the chain event, where
the goal objects ended, solved or not and why an action was INVALID — so it never reveals a solution
the attempt did not produce. Format and examples: docs/feedback.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.action_spaces import range_text
from sim import render
from sim.coords import ImageFrame
from sim.labels import scene_label
from sim.outcome import Event, Outcome, SimulationStatus
from sim.replay import Replay

# Why an action was INVALID, in words (reason codes: docs/outcome.md "invalid_reason").
INVALID_REASONS = {
    "out_of_range": "the action is outside the allowed range (x, y in [0, 255], r in [2, 32])",
    "outside_scene": "the ball does not fit inside the scene",
    "occludes_scene_body": "the ball overlaps an object of the scene",
}
WALLS = ("the floor", "the left wall", "the top wall", "the right wall")  # PHYRE body indices 0-3
KEY_FRAMES = ("first_collision", "chain", "final")  # in time order; absent events give no frame


@dataclass(frozen=True, slots=True)
class KeyFrame:
    """One picture of the rollout: which moment, at which step, as a 256x256 PNG."""

    name: str
    step: int
    png: bytes


@dataclass(frozen=True, slots=True)
class Feedback:
    """The feedback on one attempt: the text and the key frames, in time order."""

    text: str
    frames: tuple[KeyFrame, ...]


def _xy(x: float, y: float) -> str:
    return f"[{round(x)}, {round(y)}]"


def _placed(outcome: Outcome) -> str:
    action = outcome.action
    if action is None:
        return "The action could not be placed in the scene."
    if action.tool:
        return f"You placed the [RED OBJECT] (tool {action.tool}) at {_xy(action.x, action.y)}."
    return f"You placed the [RED BALL] at {_xy(action.x, action.y)} with radius [{round(action.r)}]."


def _actor(outcome: Outcome) -> str:
    """The action object's name in the prompt: Virtual Tools' tool is the RED OBJECT."""
    return "the [RED OBJECT]" if outcome.action and outcome.action.tool else "the [RED BALL]"


def _collision(replay: Replay, event: Event | None) -> str:
    outcome = replay.outcome
    actor = _actor(outcome)
    if event is None:
        first = outcome.first_contact_index
        touched = WALLS[first] if first is not None and first < len(WALLS) else None
        first_touch = f"; it first touched {touched}" if touched and outcome.env == "phyre" else ""
        return f"First collision: none — {actor} hit no object{first_touch}."
    target = replay.scene.bodies[event.target_index] if event.target_index is not None else None
    where = f"the [{event.target}] at the contact point {_xy(*event.point)}"
    if target is not None and not target.dynamic:
        way = f"; {actor} bounced off towards [{event.direction}]" if event.direction else ""
        return f"First collision: {actor} hit {where}, which does not move{way}."
    parts = [f"pushing it towards [{event.direction}]"] if event.direction else []
    if event.rotation:
        parts.append(f"turning it [{event.rotation}]")
    return f"First collision: {actor} hit {where}{', ' + ' and '.join(parts) if parts else ''}."


def _chain(event: Event | None, goal_name: str) -> str:
    if event is None:
        return f"Chain: the [{goal_name}] never moved."
    turn = f", turning [{event.rotation}]" if event.rotation else ""
    way = f" [{event.direction}]" if event.direction else ""
    return f"Chain: the [{event.target}] started to move{way} at point {_xy(*event.point)}{turn}."


def _ends(replay: Replay) -> str:
    scene, goal = replay.scene, replay.scene.goal
    last = replay.frames[-1] if replay.frames else None
    frame = ImageFrame(scene.width, scene.height)
    parts = []
    for index in (goal.body1, goal.body2):
        body = scene.bodies[index]
        x, y = frame.to_image(*(last.poses[index][:2] if last is not None else body.position))
        parts.append(f"the [{body.name}] is at [{scene_label(x, y)}] {_xy(x, y)}")
    return f"At the end: {'; '.join(parts)}."


def _result(outcome: Outcome, goal: str, action_space: str | None) -> str:
    if outcome.status is SimulationStatus.INVALID:
        why = INVALID_REASONS.get(outcome.invalid_reason or "", outcome.invalid_reason or "it is not allowed")
        allowed = range_text(outcome.env, action_space) if action_space else None
        if outcome.invalid_reason == "out_of_range" and allowed:  # the range of the space the action was read in
            why = f"the action is outside the allowed range of the {action_space} action space ({allowed})"
        return f"Result: INVALID — {why}; nothing was simulated."
    if outcome.status is SimulationStatus.SOLVED:
        return f"Result: SOLVED — {goal} (step {outcome.steps})."
    return f"Result: NOT SOLVED — it is not true at the end that {goal}."


def feedback(replay: Replay, action_space: str | None = None) -> Feedback:
    """The feedback text and key frames of one attempt's replay (`action_space`: the space it was read in)."""
    outcome, scene = replay.outcome, replay.scene
    goal_names = (scene.bodies[scene.goal.body1].name, scene.bodies[scene.goal.body2].name)
    relation = "is inside" if scene.goal.relation != "TOUCHING" else "touches"
    goal = f"the [{goal_names[0]}] {relation} the [{goal_names[1]}]"
    lines = [_placed(outcome), _result(outcome, goal, action_space)]
    frames: list[KeyFrame] = []
    if outcome.status is not None and outcome.status is not SimulationStatus.INVALID:
        events = {e.subject: e for e in outcome.events}
        lines += [_collision(replay, events.get("ACTION")), _chain(events.get("CHAIN"), goal_names[0]),
                  _ends(replay)]
        steps = {"first_collision": events["ACTION"].step if "ACTION" in events else None,
                 "chain": events["CHAIN"].step if "CHAIN" in events else None,
                 "final": replay.frames[-1].step if replay.frames else None}
        for name in KEY_FRAMES:
            step = steps[name]
            shot = None if step is None else replay.frame_at(step)
            if shot is not None:
                frames.append(KeyFrame(name, shot.step, render.png(scene, replay.action_body, shot)))
    else:
        frames.append(KeyFrame("initial", 0, render.png(scene, replay.action_body)))
    return Feedback("\n".join(lines), tuple(frames))
