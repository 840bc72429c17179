"""sim/vtools/prompt.py: the appendix Virtual-Tool prompt with the red object's shape filled in."""

from __future__ import annotations

import pytest

from sim.errors import UnknownTaskError
from sim.vtools import VToolsEnvironment


def test_prompt_fill_in() -> None:
    env = VToolsEnvironment()
    text = env.prompt("Basic", "obj1")
    assert text.startswith("You are a physics reasoning agent in the VIRTUAL TOOL environment.")
    assert "<RED_OBJECT_SHAPE>" not in text and "<image>" in text
    assert "The RED OBJECT has shape TRAPEZOID of about 26x13 pixels" in text
    assert "SQUARE of about 17x17" in env.prompt("Basic", "obj2")
    assert "BAR of about 34x4" in env.prompt("Basic", "obj3")
    assert env.prompt("Basic") == text  # obj1 by default
    assert "COMPOUND of 5 convex pieces" in env.prompt("Falling_A", "obj3")


def test_prompt_errors() -> None:
    env = VToolsEnvironment()
    with pytest.raises(UnknownTaskError):
        env.prompt("Nope", "obj1")
    with pytest.raises(ValueError):
        env.prompt("Basic", "obj9")
