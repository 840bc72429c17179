"""PHYRE action mapping and PHYRE's INVALID rules, against the real PHYRE's answers."""

from __future__ import annotations

import pytest

from sim.errors import BadActionError
from sim.phyre.actions import (
    OCCLUDES_BODY, OUT_OF_RANGE, OUTSIDE_SCENE, Ball, map_action, map_normalized, map_pixel, occluded_body,
)
from sim.phyre.tasks import load_scene
from reference import phyre_reference

REFERENCE = phyre_reference()


def test_quantisation_truncates_position_and_rounds_radius_half_to_even() -> None:
    mapped = map_normalized([0.5, 0.5, 0.5])  # x_f = y_f = 127.5, r_f = 17.0
    assert mapped.ball == Ball(127, 127, 17)
    assert map_normalized([0.5, 0.5, 0.05]).ball.r == 4  # r_f = 3.5 rounds to even
    assert map_normalized([0.5, 0.5, 0.15]).ball.r == 6  # r_f = 6.5 rounds to even


@pytest.mark.parametrize(
    ("action", "reason"),
    [([1.01, 0.5, 0.5], OUT_OF_RANGE), ([0.5, -0.001, 0.5], OUT_OF_RANGE), ([0.5, 0.5, 1.5], OUT_OF_RANGE),
     ([0.0, 0.5, 0.0], OUTSIDE_SCENE), ([0.5, 1.0, 0.5], OUTSIDE_SCENE), ([0.05, 0.5, 0.5], OUTSIDE_SCENE)],
)
def test_range_and_scene_checks(action: list[float], reason: str) -> None:
    assert map_normalized(action).invalid_reason == reason


def test_in_scene_check_uses_floats_before_quantising() -> None:
    # r_f = 2 + 30 * a2; x_f just below r_f is outside even if int(x_f) would not be.
    a2 = 0.1  # r_f = 5.0
    assert map_normalized([4.99 / 255, 0.5, a2]).invalid_reason == OUTSIDE_SCENE
    assert map_normalized([5.0 / 255 + 1e-9, 0.5, a2]).invalid_reason is None


def test_occlusion_includes_walls_and_allows_exact_touching() -> None:
    scene = load_scene("00000:000")
    assert occluded_body(scene, Ball(100, 5, 5)) is None  # touches the floor (top at y = 0) exactly
    assert occluded_body(scene, Ball(100, 4, 5)) == 0  # overlaps the floor wall
    green = scene.bodies[scene.goal.body1]
    gx, gy = (int(v) for v in green.position)
    assert occluded_body(scene, Ball(gx, gy, 3)) == green.index


def test_pixel_action_is_the_image_frame_of_the_same_ball() -> None:
    # The image's bottom edge (y = 256) is the floor (y = 0); x is unchanged.
    assert map_pixel([100, 156, 10]).ball == Ball(100, 100, 10)
    assert map_pixel([100, 156, 10.4]).ball.r == 10
    assert map_pixel([256, 100, 10]).invalid_reason == OUT_OF_RANGE
    assert map_pixel([100, 100, 33]).invalid_reason == OUT_OF_RANGE
    assert map_pixel([3, 100, 10]).invalid_reason == OUTSIDE_SCENE


@pytest.mark.parametrize("bad", [[1, 2], [1, 2, 3, 4], ["a", 1, 2], None, 5, [float("nan"), 0, 0]])
def test_unreadable_actions_raise_a_typed_error(bad: object) -> None:
    with pytest.raises(BadActionError) as info:
        map_action(bad, "normalized")  # type: ignore[arg-type]
    assert info.value.field == "action"


def test_unknown_action_space_names_the_field() -> None:
    with pytest.raises(BadActionError) as info:
        map_action([0.5, 0.5, 0.5], "polar")
    assert info.value.field == "action_space"


def test_invalid_agrees_with_real_phyre_and_balls_are_placed_alike() -> None:
    for row in REFERENCE["sample"] + REFERENCE["solutions"]:
        mapped = map_normalized(row["action"])
        reason = mapped.invalid_reason
        if reason is None and occluded_body(load_scene(row["task_id"]), mapped.ball) is not None:
            reason = OCCLUDES_BODY
        expected = {"outside_scene_or_range": (OUT_OF_RANGE, OUTSIDE_SCENE), "occludes_scene_body": (OCCLUDES_BODY,)}
        if row["status"] == "INVALID":
            assert reason in expected[row["invalid_reason"]], row
        else:
            assert reason is None, row
            assert [mapped.ball.x, mapped.ball.y, mapped.ball.r] == row["ball_px"]


def test_pixel_to_normalized_maps_back_to_the_same_ball() -> None:
    import numpy as np

    from sim.phyre.actions import pixel_to_normalized

    pixels = np.array([[2, 2, 2], [224, 224, 32], [51, 39, 23], [128.7, 200.2, 10.5], [3, 250, 3], [254, 254, 2]])
    for pixel, normalized in zip(pixels, pixel_to_normalized(pixels), strict=True):
        assert map_normalized(normalized) == map_pixel(pixel) and map_pixel(pixel).invalid_reason is None
