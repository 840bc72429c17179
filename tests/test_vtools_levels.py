"""sim/vtools/levels.py and scenes.py: the shipped levels, splits, colour remap and physics."""

from __future__ import annotations

import math

import pytest

from sim.errors import UnknownSplitError, UnknownTaskError
from sim.scene import Color, ShapeType
from sim.vtools import VToolsEnvironment
from sim.vtools.levels import level, task_ids
from sim.vtools.scenes import scene

ORIGINAL = (
    "Basic", "Bridge", "Catapult", "Chaining", "Falling_A", "Falling_B", "Gap", "Launch_A",
    "Launch_B", "Prevention_A", "Prevention_B", "SeeSaw", "Shafts_A", "Shafts_B", "Table_A",
    "Table_B", "Unbox", "Unsupport",
)
BLOCK_ZONES = {"Chaining", "Falling_B", "Shafts_A", "Shafts_B", "Unsupport"}  # docs/vtools.md "Levels"


def test_splits_and_ids() -> None:
    env = VToolsEnvironment()
    assert env.splits() == ("original", "validation")
    assert env.task_ids() == ORIGINAL
    assert env.task_ids("original") == ORIGINAL
    assert len(env.task_ids("validation")) == 10
    assert not set(env.task_ids("validation")) & set(ORIGINAL)


def test_unknown_level_and_split() -> None:
    with pytest.raises(UnknownTaskError):
        level("NoSuchLevel")
    with pytest.raises(UnknownTaskError):
        VToolsEnvironment().scene("NoSuchLevel")
    with pytest.raises(UnknownSplitError):
        task_ids("test")


@pytest.mark.parametrize("task_id", ORIGINAL)
def test_colour_remap(task_id: str) -> None:
    sc = scene(task_id)
    rule = sc.extra["rule"]
    for body in sc.bodies:
        if body.index in rule.objects:
            assert body.color == Color.GREEN
        elif body.index == rule.region:
            assert body.color == Color.BLUE
        elif body.shape_type == ShapeType.ZONE:
            assert body.color == Color.DARK_GRAY and body.sensor
        else:
            assert body.color == (Color.GRAY if body.dynamic else Color.BLACK)
    zones = [b for b in sc.bodies if b.shape_type == ShapeType.ZONE]
    assert bool(zones) == (task_id in BLOCK_ZONES)
    assert sum(b.is_wall for b in sc.bodies) == 4
    assert sc.width == sc.height == 600


def test_basic_scene_physics() -> None:
    sc = scene("Basic")
    names = [p.name for p in sc.extra["physics"]]
    ball = sc.bodies[names.index("Ball")]
    phys = sc.extra["physics"][ball.index]
    assert ball.name == "GREEN BALL" and ball.position == (100.0, 215.0)
    assert phys.mass == pytest.approx(math.pi * 15 * 15)  # density 1 x area (main.js PGBall)
    assert phys.moment == pytest.approx(phys.mass * 15 * 15 / 2)
    assert phys.friction == phys.elasticity == 0.5
    goal = sc.bodies[names.index("Goal")]
    assert goal.name == "BLUE JAR" and sc.extra["physics"][goal.index].sensor is not None
    assert sc.bodies[names.index("Table")].name == "BLACK BAR"
    assert sc.goal.body1 == ball.index and sc.goal.body2 == goal.index
    assert sc.extra["rule"].kind == "in" and sc.extra["rule"].duration == 2


def test_many_in_goal_levels() -> None:
    rule = scene("Unsupport").extra["rule"]
    assert rule.kind == "many" and len(rule.objects) == 3 and rule.duration == 1


def test_levels_are_read_from_the_folder_given(tmp_path) -> None:
    # A folder with one level per split, copied from the configured one: the loader reads that folder.
    import shutil

    from sim.vtools.levels import levels_folder, load_levels

    source = levels_folder()
    for split, name in (("Original", "Basic"), ("Validation", sorted((source / "Validation").glob("*.json"))[0].stem)):
        (tmp_path / split).mkdir()
        shutil.copy(source / split / f"{name}.json", tmp_path / split / f"{name}.json")
    levels = load_levels(tmp_path)
    assert [lv.split for lv in levels.values()] == ["original", "validation"]
    assert levels["Basic"].world == level("Basic").world


def test_a_missing_levels_folder_is_a_typed_error_naming_the_setting(tmp_path, monkeypatch) -> None:
    from sim.errors import LevelsNotFoundError, SimError
    from sim.vtools.levels import LEVELS_SETTING, load_levels

    with pytest.raises(LevelsNotFoundError) as missing:
        load_levels(tmp_path / "nowhere")
    assert isinstance(missing.value, SimError) and missing.value.field == "VAORA_VTOOLS_LEVELS"
    assert "VAORA_VTOOLS_LEVELS" in str(missing.value) and "nowhere" in str(missing.value)
    (tmp_path / "Original").mkdir()
    (tmp_path / "Validation").mkdir()
    (tmp_path / "Original" / "Broken.json").write_text("{not json")
    (tmp_path / "Validation" / "Fine.json").write_text("{}")
    with pytest.raises(LevelsNotFoundError, match="Broken.json"):
        load_levels(tmp_path)
    monkeypatch.setenv(LEVELS_SETTING, str(tmp_path / "nowhere"))
    with pytest.raises(LevelsNotFoundError, match="VAORA_VTOOLS_LEVELS"):
        task_ids()


def test_phyre_needs_no_levels_folder(tmp_path) -> None:
    # A fresh interpreter with the setting pointing nowhere: PHYRE tasks load and simulate.
    import os
    import subprocess
    import sys

    code = ("import sim; env = sim.get('phyre'); o = env.simulate('00000:000', [0.5, 0.5, 0.5], 'normalized');"
            " print(len(env.task_ids()), o.status)")
    env = {**os.environ, "VAORA_VTOOLS_LEVELS": str(tmp_path / "nowhere")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == "2500"
