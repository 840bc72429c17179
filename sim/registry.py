"""Environments register here by name; the service never branches on the environment."""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from functools import cache
from typing import Any, Protocol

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


# Every environment: its name -> "module:class" of its `Environment`, imported on first use. Adding one
# is its own package (e.g. sim/craft/) plus one line here (or a `register` call).
ENVIRONMENTS: dict[str, str] = {
    "phyre": "sim.phyre:PhyreEnvironment",
    "vtools": "sim.vtools:VToolsEnvironment",
}
_OPTIONS: dict[str, dict[str, Any]] = {}  # constructor keywords per environment (`configure`)


def register(name: str, factory: str) -> None:
    """Add an environment: `factory` is "module:class" (a class or function taking its options)."""
    if name in ENVIRONMENTS:
        raise ValueError(f"env {name!r} is registered already")
    ENVIRONMENTS[name] = factory


def configure(name: str, **options: Any) -> None:
    """The keywords an environment is built with (e.g. `engine="pymunk"`); the next `get` uses them.

    The caller's settings decide them (`service.settings.Settings.env_options`): nothing in `sim` reads
    the process environment.
    """
    if _OPTIONS.get(name, {}) != options:
        _OPTIONS[name] = dict(options)
        get.cache_clear()


def names() -> tuple[str, ...]:
    """The registered environment names."""
    return tuple(sorted(ENVIRONMENTS))


@cache
def get(name: str) -> Environment:
    """The environment registered under `name` (built once per process, with its `configure` options)."""
    try:
        factory = ENVIRONMENTS[name]
    except (KeyError, TypeError):
        raise UnknownEnvironmentError(
            f"unknown env {name!r}; known: {', '.join(names())}"
        ) from None
    module, _, attr = factory.partition(":")
    return getattr(importlib.import_module(module), attr)(**_OPTIONS.get(name, {}))
