"""Multi-turn feedback: the text and key frames describe exactly the attempt's own rollout."""

from __future__ import annotations

import io
import re

import pytest
from PIL import Image

import sim
from sim.coords import ImageFrame
from sim.labels import scene_label
from sim.narration import INVALID_REASONS, feedback
from sim.outcome import SimulationStatus
from reference import phyre_reference

REFERENCE = phyre_reference()
SOLVED = REFERENCE["solutions"][1]  # 00001:050: the ball's first contact is a scene body
INVALID = REFERENCE["sample"][0]  # occludes_scene_body
NOT_SOLVED = ("00000:000", [80, 120, 12])  # hits the green ball, which rolls on past the blue one


def _numbers(line: str) -> list[list[int]]:
    return [[int(v) for v in m.split(",")] for m in re.findall(r"\[(-?\d+(?:, -?\d+)*)\]", line)]


def test_not_solved_attempt_states_its_collision_chain_and_end() -> None:
    replay = sim.get("phyre").replay(NOT_SOLVED[0], NOT_SOLVED[1], "pixel")
    fb = feedback(replay)
    lines = fb.text.splitlines()
    assert lines[0] == "You placed the [RED BALL] at [80, 120] with radius [12]."
    assert lines[1].startswith("Result: NOT SOLVED")
    hit = next(e for e in replay.outcome.events if e.subject == "ACTION")
    assert f"hit the [{hit.target}] at the contact point [{round(hit.point[0])}, {round(hit.point[1])}]" in lines[2]
    assert f"towards [{hit.direction}]" in lines[2]
    chain = next(e for e in replay.outcome.events if e.subject == "CHAIN")
    assert f"the [{chain.target}] started to move [{chain.direction}]" in lines[3]
    # The end positions are the last recorded frame's, in image pixels, with their scene labels.
    scene, last = replay.scene, replay.frames[-1]
    frame = ImageFrame(scene.width, scene.height)
    x, y = frame.to_image(*last.poses[scene.goal.body1][:2])
    assert f"[{scene.bodies[scene.goal.body1].name}] is at [{scene_label(x, y)}] [{round(x)}, {round(y)}]" in lines[4]
    assert [k.name for k in fb.frames] == ["first_collision", "chain", "final"]
    assert fb.frames[0].step >= hit.step and fb.frames[-1].step == last.step


def test_solved_attempt_says_so_with_the_step() -> None:
    replay = sim.get("phyre").replay(SOLVED["task_id"], SOLVED["action"], "normalized")
    assert replay.outcome.status is SimulationStatus.SOLVED
    fb = feedback(replay)
    green, goal = (replay.scene.bodies[i].name for i in (replay.scene.goal.body1, replay.scene.goal.body2))
    assert fb.text.splitlines()[1] == (
        f"Result: SOLVED — the [{green}] touches the [{goal}] (step {replay.outcome.steps}).")


def test_invalid_attempt_says_why_and_shows_the_placement() -> None:
    replay = sim.get("phyre").replay(INVALID["task_id"], INVALID["action"], "normalized")
    fb = feedback(replay)
    assert fb.text.splitlines()[1] == f"Result: INVALID — {INVALID_REASONS['occludes_scene_body']}; nothing was simulated."
    assert "First collision" not in fb.text and [k.name for k in fb.frames] == ["initial"]


def test_key_frames_are_scene_pictures_of_their_steps() -> None:
    replay = sim.get("phyre").replay(NOT_SOLVED[0], NOT_SOLVED[1], "pixel")
    for key in feedback(replay).frames:
        image = Image.open(io.BytesIO(key.png))
        assert image.size == (256, 256) and image.format == "PNG"
    first, final = feedback(replay).frames[0], feedback(replay).frames[-1]
    assert first.png != final.png  # the green ball has moved


def test_feedback_is_deterministic_and_replay_matches_simulate() -> None:
    env = sim.get("phyre")
    a, b = env.replay(*NOT_SOLVED, "pixel"), env.replay(*NOT_SOLVED, "pixel")
    assert feedback(a) == feedback(b)
    assert a.outcome == env.simulate(*NOT_SOLVED, "pixel")


def test_feedback_mentions_only_this_attempt() -> None:
    """Every coordinate in the text is the action's, an event point or a goal body's end position."""
    replay = sim.get("phyre").replay(NOT_SOLVED[0], NOT_SOLVED[1], "pixel")
    allowed = [[80, 120], [12]]
    allowed += [[round(v) for v in e.point] for e in replay.outcome.events]
    scene, frame = replay.scene, ImageFrame(replay.scene.width, replay.scene.height)
    for index in (scene.goal.body1, scene.goal.body2):
        allowed.append([round(v) for v in frame.to_image(*replay.frames[-1].poses[index][:2])])
    for line in feedback(replay).text.splitlines():
        for numbers in _numbers(line):
            assert numbers in allowed, (line, numbers)


@pytest.mark.parametrize("action", [[300, 400], [100, 500]])
def test_virtual_tools_feedback_names_the_tool(action: list[int]) -> None:
    replay = sim.get("vtools").replay("Basic", action, "world", "obj2")
    fb = feedback(replay)
    assert "(tool obj2)" in fb.text.splitlines()[0] and "[RED OBJECT]" in fb.text
    assert replay.outcome == sim.get("vtools").simulate("Basic", action, "world", "obj2")
