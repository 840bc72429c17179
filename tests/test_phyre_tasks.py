"""PHYRE tasks: ids, scenes, names, splits, load time."""

from __future__ import annotations


import pytest

from sim.errors import UnknownSplitError, UnknownTaskError
from sim.phyre.tasks import PAPER_TEST_TEMPLATES, all_task_ids, load_scene, split_task_ids
from sim.scene import Color, ShapeType


def test_all_ball_tier_tasks_with_official_ids() -> None:
    ids = all_task_ids()
    assert len(ids) == 2500
    assert ids[0] == "00000:000" and ids[-1] == "00024:693"
    assert all(len(i) == 9 and i[5] == ":" for i in ids)
    assert all(sum(i.startswith(f"{t:05d}:") for i in ids) == 100 for t in range(25))
    assert {i[:5] for i in ids} == {f"{t:05d}" for t in range(25)}


def test_scene_model_of_a_task() -> None:
    scene = load_scene("00000:000")
    assert scene.width == scene.height == 256
    assert [b.is_wall for b in scene.bodies[:5]] == [True, True, True, True, False]
    green = scene.bodies[scene.goal.body1]
    assert green.color == Color.GREEN and green.dynamic and green.name == "GREEN BALL"
    assert green.shape_type == ShapeType.BALL and green.diameter == 15.0
    assert scene.bodies[scene.goal.body2].name == "BLUE BALL"
    x0, y0, x1, y1 = green.bbox()
    assert (x1 - x0) == pytest.approx(15.0) and (y1 - y0) == pytest.approx(15.0)
    assert "green ball" in scene.description


def test_names_cover_the_prompt_vocabulary() -> None:
    names = {b.name for t in all_task_ids() for b in load_scene(t).objects()}
    assert {"GREEN BALL", "BLACK BAR", "BLUE JAR", "PURPLE BAR", "GRAY JAR", "GRAY BALL"} <= names
    assert all(n.split()[0] in {"GREEN", "BLUE", "PURPLE", "GRAY", "BLACK"} for n in names)


def test_goal_pairs_are_green_with_blue_or_purple() -> None:
    kinds = {(load_scene(t).bodies[load_scene(t).goal.body1].color,
              load_scene(t).bodies[load_scene(t).goal.body2].color) for t in all_task_ids()}
    assert kinds == {(Color.GREEN, Color.BLUE), (Color.GREEN, Color.PURPLE)}


def test_unknown_task_is_a_typed_error_naming_the_field() -> None:
    with pytest.raises(UnknownTaskError) as info:
        load_scene("99999:000")
    assert info.value.field == "task_id"


@pytest.mark.parametrize("name", ["cross1", "cross2", "cross3"])
def test_paper_splits(name: str) -> None:
    test = split_task_ids(f"{name}-test")
    train = split_task_ids(f"{name}-train")
    assert {t[:5] for t in test} == set(PAPER_TEST_TEMPLATES[name])
    assert len(test) == 500 and len(train) == 2000 and not set(test) & set(train)


def test_phyre_folds() -> None:
    within = split_task_ids("within-0-test")
    assert len(within) == 500 and all(sum(t.startswith(f"{k:05d}") for t in within) == 20 for k in range(25))
    cross = split_task_ids("cross-0-test")
    assert len({t[:5] for t in cross}) == 5 and len(cross) == 500
    assert split_task_ids("cross-1-test") != cross  # a fold per seed
    assert set(split_task_ids("within-3-train")) | set(split_task_ids("within-3-test")) == set(all_task_ids())


def test_unknown_split() -> None:
    with pytest.raises(UnknownSplitError):
        split_task_ids("within-10-test")
