"""sim/vtools/jsworld.py: the chipmunk-js reference engine (skipped where node is missing)."""

from __future__ import annotations

import shutil

import pytest

from sim.outcome import SimulationStatus
from sim.vtools import VToolsEnvironment

pytestmark = pytest.mark.skipif(shutil.which("node") is None, reason="Node.js not installed")


@pytest.fixture(scope="module")
def env() -> VToolsEnvironment:
    return VToolsEnvironment("chipmunk-js")


def test_tool_games_unit_test(env: VToolsEnvironment) -> None:
    # tool-games environment/unit_test.py: obj1 at (85, 400) wins at 7.1 s, (85, 440) does not.
    win = env.simulate("Basic", [85, 400], "world", "obj1")
    assert win.status is SimulationStatus.SOLVED and win.steps == 71
    assert env.simulate("Basic", [85, 440], "world", "obj1").status is SimulationStatus.NOT_SOLVED
    assert env.simulate("Basic", [130, 80], "world", "obj3").status is SimulationStatus.INVALID


def test_deterministic_and_same_outcome_shape(env: VToolsEnvironment) -> None:
    a = env.simulate("Falling_A", [245.84210395813, 44.842105865478494], "world", "obj1").to_dict()
    assert a == env.simulate("Falling_A", [245.84210395813, 44.842105865478494], "world", "obj1").to_dict()
    assert a["action_status"] == "SOLVED"  # the dev set's reference outcome
    b = VToolsEnvironment("pymunk").simulate("Falling_A", [245.84210395813, 44.842105865478494], "world", "obj1")
    assert a.keys() == b.to_dict().keys() and a["objects"] == b.to_dict()["objects"]
    assert [e["subject"] for e in a["events"]] == ["ACTION", "CHAIN"]


def test_unknown_engine() -> None:
    with pytest.raises(ValueError):
        VToolsEnvironment("box2d")


def test_same_outcome_whatever_ran_before(env: VToolsEnvironment) -> None:
    first = env.simulate("Unbox", [551, 278], "world", "obj1").to_dict()
    env.simulate("Unsupport", [66, 533], "world", "obj1")
    assert env.simulate("Unbox", [551, 278], "world", "obj1").to_dict() == first


def test_a_node_that_cannot_load_chipmunk_is_a_clear_error(tmp_path) -> None:
    # The outer edge faked: a `node` that fails as Node.js does when node_modules/chipmunk is missing.
    from sim.vtools.jsworld import ChipmunkJsEngine
    from sim.vtools.scenes import scene

    fake = tmp_path / "node"
    fake.write_text("#!/bin/sh\necho \"Error: Cannot find module 'chipmunk'\" >&2\nexit 1\n")
    fake.chmod(0o755)
    engine = ChipmunkJsEngine(node=str(fake))
    with pytest.raises(RuntimeError, match="chipmunk@6.1.2"):
        engine.rollout(scene("Basic"), None, 10)
    engine.close()
