"""Stored episodes of the stateful protocols (OpenEnv, MCP): a bounded, idle-reaped map of attempt lists.

An episode is its task, its settings and its attempts so far; everything else (feedback, rewards, done)
is recomputed from the attempts through the stateless `/feedback` path. So a stored episode survives a
dead worker or a dropped socket: the next step re-sends the attempts to any worker. The store itself
holds no I/O and no clock of its own (the caller's `clock` decides when an episode is idle).
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from service.errors import ItemError, item_error

EPISODE_ID_CHARS = 255  # OpenEnv's ResetRequest.episode_id max_length


@dataclass(frozen=True, slots=True)
class EpisodeSpec:
    """What an episode plays: its task and the reward settings every attempt is scored with.

    Attributes:
        env: environment name; task_id: the task every attempt plays.
        max_attempts: K, the attempts the episode may take (1 to the /feedback limit).
        options: the `/feedback` item fields besides `attempts` (expert, expert_split, reward, discount,
            frames), as given.
        tool: Virtual Tools tool named at reset (the prompt's), or None.
    """

    env: str
    task_id: str
    max_attempts: int
    options: dict[str, Any] = field(default_factory=dict)
    tool: str | None = None


@dataclass(frozen=True, slots=True)
class Episode:
    """One stored episode: its id, spec, attempts (as `/feedback` takes them) and the last answer.

    Attributes:
        id: the episode id (given at reset or made).
        spec: what it plays.
        attempts: the attempts so far, first first, each a `/feedback` attempt object.
        last: the last attempt's `/feedback` answer, or None before the first attempt.
        prompt: the task's prompt text; image: its initial scene, PNG base64.
    """

    id: str
    spec: EpisodeSpec
    prompt: str
    image: str
    attempts: tuple[dict[str, Any], ...] = ()
    last: dict[str, Any] | None = None

    @property
    def solved(self) -> bool:
        """The last attempt solved the task (the episode then ends)."""
        return self.last is not None and self.last.get("status") == "SOLVED"

    @property
    def done(self) -> bool:
        """Solved, or out of attempts."""
        return self.solved or len(self.attempts) >= self.spec.max_attempts

    def with_attempt(self, attempt: dict[str, Any], answer: dict[str, Any]) -> Episode:
        """This episode after one more attempt and its `/feedback` answer."""
        return replace(self, attempts=(*self.attempts, attempt), last=answer)


class SessionError(Exception):
    """A session refusal as a typed error value (`error`), raised by the store."""

    def __init__(self, error: ItemError) -> None:
        super().__init__(error.message)
        self.error = error


@dataclass(slots=True)
class _Slot:
    episode: Episode
    seen: float
    busy: bool = False


class SessionStore:
    """At most `max_sessions` episodes, each dropped after `idle_timeout_s` without a call.

    One step at a time per episode: `begin` marks it busy (a second concurrent step is refused),
    `finish` stores the new episode and frees it, `abort` frees it unchanged.
    """

    def __init__(
        self, max_sessions: int, idle_timeout_s: float, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if max_sessions < 1 or not idle_timeout_s > 0:
            raise ValueError("max_sessions must be >= 1 and idle_timeout_s > 0")
        self.max_sessions = max_sessions
        self.idle_timeout_s = idle_timeout_s
        self._clock = clock
        self._slots: dict[str, _Slot] = {}

    def __len__(self) -> int:
        return len(self._slots)

    def __contains__(self, episode_id: object) -> bool:
        return episode_id in self._slots

    def new_id(self, wanted: str | None = None) -> str:
        """`wanted` when free and well-formed, else a fresh random id.

        Raises:
            SessionError: `wanted` is taken by a stored episode or too long.
        """
        if wanted is None:
            return secrets.token_hex(16)
        if not wanted or len(wanted) > EPISODE_ID_CHARS:
            raise SessionError(item_error("invalid", "episode_id", f"episode_id: 1 to {EPISODE_ID_CHARS} "
                                          f"characters, got {len(wanted)}"))
        self.reap()
        if wanted in self._slots:
            raise SessionError(item_error("episode_exists", "episode_id", f"episode_id: {wanted[:64]!r} is "
                                          "a stored episode; resume it, or close it first"))
        return wanted

    def add(self, episode: Episode) -> None:
        """Store a new episode.

        Raises:
            SessionError: `capacity_reached` with `max_sessions` episodes stored (after reaping idle ones).
        """
        self.reap()
        if episode.id in self._slots:
            raise SessionError(item_error("episode_exists", "episode_id", f"episode_id: {episode.id[:64]!r} "
                                          "is a stored episode"))
        if len(self._slots) >= self.max_sessions:
            raise SessionError(item_error(
                "capacity_reached", "request", f"{len(self._slots)} episodes open, limit {self.max_sessions} "
                f"(VAORA_MAX_SESSIONS); close one or retry after VAORA_SESSION_IDLE_S"))
        self._slots[episode.id] = _Slot(episode, self._clock())

    def get(self, episode_id: str) -> Episode:
        """The stored episode (its idle clock restarts).

        Raises:
            SessionError: `unknown_episode` when it never existed, was closed or sat idle too long.
        """
        slot = self._slot(episode_id)
        slot.seen = self._clock()
        return slot.episode

    def begin(self, episode_id: str) -> Episode:
        """Take the episode for one step.

        Raises:
            SessionError: `unknown_episode`; `episode_busy` while another step of it runs.
        """
        slot = self._slot(episode_id)
        if slot.busy:
            raise SessionError(item_error("episode_busy", "episode_id", f"episode_id: {episode_id[:64]!r} "
                                          "has a step running; send the next one after its answer"))
        slot.busy, slot.seen = True, self._clock()
        return slot.episode

    def finish(self, episode: Episode) -> None:
        """Store the episode after its step and free it (a no-op when it was dropped meanwhile)."""
        slot = self._slots.get(episode.id)
        if slot is not None:
            slot.episode, slot.busy, slot.seen = episode, False, self._clock()

    def abort(self, episode_id: str) -> None:
        """Free the episode unchanged (its step failed)."""
        slot = self._slots.get(episode_id)
        if slot is not None:
            slot.busy, slot.seen = False, self._clock()

    def drop(self, episode_id: str) -> bool:
        """Forget the episode; True when it was stored."""
        return self._slots.pop(episode_id, None) is not None

    def reap(self) -> list[str]:
        """Drop every episode idle past the timeout (a running step keeps its episode); their ids."""
        now = self._clock()
        stale = [key for key, slot in self._slots.items()
                 if not slot.busy and now - slot.seen > self.idle_timeout_s]
        for key in stale:
            del self._slots[key]
        return stale

    def _slot(self, episode_id: str) -> _Slot:
        self.reap()
        slot = self._slots.get(episode_id)
        if slot is None:
            raise SessionError(item_error(
                "unknown_episode", "episode_id", f"episode_id: {episode_id[:64]!r} is not open (never "
                f"started, closed, or idle past {self.idle_timeout_s:g} s: VAORA_SESSION_IDLE_S)"))
        return slot
