"""RewardConfig and presets refuse bad parameters with the messages callers see, and accept the edges."""

from __future__ import annotations

import pytest

from service.vaora import REWARD_PRESETS, RewardConfig
from service.vaora.presets import get_preset


@pytest.mark.parametrize("name", ["max_collision_lines", "max_placement_lines"])
def test_line_limits_start_at_zero(name: str) -> None:
    assert getattr(RewardConfig(**{name: 0}), name) == 0  # zero lines allowed is a valid setting
    with pytest.raises(ValueError, match=rf"^RewardConfig\.{name} must be an int >= 0, got -1$"):
        RewardConfig(**{name: -1})
    with pytest.raises(ValueError, match=rf"^RewardConfig\.{name} must be an int >= 0, got 1\.5$"):
        RewardConfig(**{name: 1.5})


def test_the_completion_limit_starts_at_one() -> None:
    assert RewardConfig(max_completion_chars=1).max_completion_chars == 1
    with pytest.raises(ValueError, match=r"^RewardConfig\.max_completion_chars must be an int >= 1, got 0$"):
        RewardConfig(max_completion_chars=0)


@pytest.mark.parametrize("value", [-0.5, float("inf"), float("nan"), "1"])
def test_weights_are_finite_and_not_negative(value: object) -> None:
    with pytest.raises(ValueError, match=r"^RewardConfig\.w_grounding must be a finite number >= 0, got "):
        RewardConfig(w_grounding=value)
    assert RewardConfig(w_grounding=0).w_grounding == 0


def test_an_unknown_preset_lists_the_known_ones() -> None:
    with pytest.raises(ValueError) as info:
        get_preset("vaora-typo")
    assert str(info.value) == f"unknown reward preset 'vaora-typo'; known: {', '.join(REWARD_PRESETS)}"
    assert all(get_preset(name).name == name for name in REWARD_PRESETS)
