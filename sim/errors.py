"""Typed errors of the simulator layer. An INVALID action is a status, never one of these."""

from __future__ import annotations


class SimError(Exception):
    """Root of the simulator's errors. `field` names the input at fault, for 4xx messages."""

    field: str = "request"

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        if field is not None:
            self.field = field


class UnknownEnvironmentError(SimError, KeyError):
    """No environment is registered under that name."""

    field = "env"

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class UnknownTaskError(SimError, KeyError):
    """The environment has no task with that id."""

    field = "task_id"

    def __str__(self) -> str:
        return str(self.args[0])


class UnknownSplitError(SimError, KeyError):
    """The environment has no split with that name."""

    field = "split"

    def __str__(self) -> str:
        return str(self.args[0])


class BadActionError(SimError, ValueError):
    """The action cannot be read at all (wrong length, not numbers, unknown space or tool).

    An action that reads fine but is out of range or occludes a body is INVALID instead.
    """

    field = "action"


class LevelsNotFoundError(SimError, FileNotFoundError):
    """An environment's data folder (named by a setting) is missing or unreadable; `field` is the setting."""

    field = "VAORA_VTOOLS_LEVELS"
