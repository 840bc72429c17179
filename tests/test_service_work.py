"""The pool's per-item work, in process: pixel actions reach the expert as the ball the simulator runs."""

from __future__ import annotations

import itertools

from sim.phyre.actions import map_normalized, map_pixel, normalized_actions


def test_pixel_actions_map_to_the_same_ball_and_validity() -> None:
    actions = [
        [x, y, r] for x, y, r in itertools.product(range(0, 256, 3), range(0, 256, 5), (2, 7, 13, 26, 32))
    ]
    normalized = normalized_actions(actions, "pixel")
    for action, norm in zip(actions, normalized, strict=True):
        by_pixel, by_norm = map_pixel(action), map_normalized(list(norm))
        assert (by_pixel.invalid_reason is None) == (by_norm.invalid_reason is None), action
        if by_pixel.invalid_reason is None:
            assert by_pixel.ball == by_norm.ball, action
