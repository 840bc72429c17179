"""Environments register here by name; the service never branches on the environment."""

from __future__ import annotations

import os

from collections.abc import Callable, Sequence
from functools import cache
from typing import Protocol

from sim.errors import UnknownEnvironmentError
from sim.outcome import Outcome
from sim.replay import Replay
from sim.scene import Scene


class Environment(Protocol):
    """What every environment offers. Task ids are strings; actions are plain sequences.

    `action_space` names how `action` is read (PHYRE: "normalized" | "pixel"; Virtual Tools:
    "world" | "pixel"). `tool` picks the action object where an environment has several.
    Errors are `sim.errors.SimError`s; an unplayable action is an INVALID Outcome instead.
    """

    name: str
    action_spaces: tuple[str, ...]

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """All task ids, or those of one split (see `splits()`)."""
        ...

    def splits(self) -> tuple[str, ...]:
        """Names of the splits `task_ids` accepts."""
        ...

    def scene(self, task_id: str) -> Scene:
        """The initial scene of a task."""
        ...

    def simulate(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> Outcome:
        """Run one action and extract its Outcome."""
        ...

    def replay(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> Replay:
        """Run one action keeping its frames (for pictures and multi-turn feedback)."""
        ...

    def render_png(
        self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
        tool: str | None = None,
    ) -> bytes:
        """The initial scene as a 256x256 PNG, with the action object drawn if given."""
        ...

    def render_gif(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> bytes:
        """The rollout as an animated GIF."""
        ...

    def prompt(self, task_id: str, tool: str | None = None) -> str:
        """The appendix prompt for this task."""
        ...


def _phyre() -> Environment:
    from sim.phyre import PhyreEnvironment

    return PhyreEnvironment()


# Which physics runs Virtual Tools: "chipmunk-js" (default: the original game's engine under node,
# 100% agreement on the dev set) or "pymunk" (pymunk 7: ~4x faster, 95.9% agreement).
VTOOLS_ENGINE_VARIABLE = "VAORA_VTOOLS_ENGINE"


def _vtools() -> Environment:
    from sim.vtools import VToolsEnvironment

    return VToolsEnvironment(engine=os.environ.get(VTOOLS_ENGINE_VARIABLE, "chipmunk-js"))


def _craft() -> Environment:
    from sim.craft.environment import CraftEnvironment

    return CraftEnvironment()


_FACTORIES: dict[str, Callable[[], Environment]] = {"phyre": _phyre, "vtools": _vtools, "craft": _craft}


def names() -> tuple[str, ...]:
    """The registered environment names, in registration order (the first is the viewer's default)."""
    return tuple(_FACTORIES)


@cache
def get(name: str) -> Environment:
    """The environment registered under `name` (built once per process)."""
    try:
        factory = _FACTORIES[name]
    except (KeyError, TypeError):
        raise UnknownEnvironmentError(
            f"unknown env {name!r}; known: {', '.join(names())}"
        ) from None
    return factory()
