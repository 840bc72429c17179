"""One multi-turn episode against the stateless `POST /feedback`: its attempts, the stop rule, its reward.

The service keeps no session, so the episode object is the only memory of what the policy tried: each
turn sends every attempt so far and reads back the feedback for the latest one and the episode reward
(docs/feedback.md). `EpisodeState` is that memory and the stop rule, without I/O: the one state machine
of both multi-turn adapters (verl's `FeedbackEpisode` below, async; TRL's `trl_multiturn.VaoraEpisode`,
blocking). A trainer keeps one episode in its per-trajectory state.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ._failures import ItemErrorLog, is_outage, outage
from .client import AsyncClient
from .errors import HTTPStatusError, ItemError, VaoraError
from .models import Feedback

MAX_ATTEMPTS = 16  # the most attempts one /feedback request may carry (docs/api.md); K is 1..16
ON_ERROR = ("raise", "zero")  # what an outage does: stop training, or end the episode with 0.0
# The keys of `FeedbackEpisode.summary()`, the same for every episode: verl stacks them across a batch.
EPISODE_KEYS = ("score", "gated", "grounding", "solved", "attempts", "ended_at", "error")
# A 4xx naming one of these fields is about this episode (its task, one attempt), not the settings:
# the episode scores 0.0 with the reason, as a refused sample does in the single-turn adapters.
EPISODE_FIELDS = ("env", "task_id", "attempts")


def check_attempts(value: Any, name: str = "max_attempts") -> int:
    """K as a whole number of attempts in 1..MAX_ATTEMPTS; ValueError naming `name` otherwise."""
    try:
        attempts = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be a whole number of attempts in 1..{MAX_ATTEMPTS}, got {value!r}") from None
    if isinstance(value, bool) or not 1 <= attempts <= MAX_ATTEMPTS:
        raise ValueError(f"{name} must be a whole number of attempts in 1..{MAX_ATTEMPTS} (the service's limit), "
                         f"got {value!r}")
    return attempts


def episode_refused(exc: VaoraError) -> bool:
    """True when the service refused this episode's own data (its task, an attempt), not a shared setting."""
    where = exc.field if isinstance(exc, HTTPStatusError | ItemError) else None
    return bool(where) and where.split(".")[0] in EPISODE_FIELDS


class EpisodeState:
    """What one episode did: the attempts sent, the service's answer to each, and whether it is over.

    Over once an attempt solved the task, K attempts were sent, or the service failed an attempt
    (`failure`). An attempt counts once sent, whether or not the service answered it.

    Args:
        max_attempts: K (1..16).
    """

    def __init__(self, max_attempts: int) -> None:
        self.max_attempts = check_attempts(max_attempts)
        self.attempts: list[dict[str, Any]] = []
        self.answers: list[Feedback] = []
        self.failure: VaoraError | None = None

    @property
    def solved(self) -> bool:
        """The latest answered attempt solved the task."""
        if not self.answers:
            return False
        last = self.answers[-1]
        return bool(last.reward.success) if last.reward is not None else last.status == "SOLVED"

    @property
    def over(self) -> bool:
        """No further attempt will be taken."""
        return self.failure is not None or self.solved or len(self.attempts) >= self.max_attempts

    def send(self, attempt: Mapping[str, Any]) -> list[dict[str, Any]]:
        """Record the next attempt; the whole episode to post. RuntimeError once the episode is over."""
        if self.over:
            raise RuntimeError("the episode is over; start a new one")
        self.attempts.append(dict(attempt))
        return list(self.attempts)

    def answered(self, feedback: Feedback) -> None:
        """The service's answer to the latest attempt."""
        self.answers.append(feedback)

    def failed(self, exc: VaoraError) -> None:
        """The service could not score the latest attempt: the episode is over."""
        self.failure = exc

    @property
    def episode(self) -> Mapping[str, Any] | None:
        """The episode reward of the attempts so far (`/feedback`'s `episode`); None before an answer or
        after a failure."""
        return self.answers[-1].episode if self.answers and self.failure is None else None


@dataclass(frozen=True, slots=True)
class Turn:
    """What one attempt got back.

    Attributes:
        text: The feedback to show the policy (the service's text for the attempt).
        score: The attempt's own single-turn score (gated + grounding; 0.0 when it was refused).
        done: The episode is over: the attempt solved the task, it was the last allowed one, or the
            service refused the episode (then `text` says why).
    """

    text: str
    score: float
    done: bool


@dataclass(frozen=True, slots=True)
class FeedbackSettings:
    """How every `FeedbackEpisode` of a run is scored and when it stops (verl's agent loop).

    Args:
        max_attempts: K, the attempts an episode may take (1 to 16); K = 1 is the single-turn reward.
        expert: `dqn`, `mc`, `sim` or `none`; the service default when None.
        expert_split: Shipped learned expert (`full`, `cross1`-`cross3`).
        reward: Reward preset; the service default when None.
        discount: The episode reward's factor per extra attempt; the service default (0.8) when None.
        on_error: What an outage does: `raise` (stop training) or `zero` (the episode scores 0.0).
    """

    max_attempts: int = 2
    expert: str | None = None
    expert_split: str | None = None
    reward: str | None = None
    discount: float | None = None
    on_error: str = "raise"

    def __post_init__(self) -> None:
        check_attempts(self.max_attempts)
        if self.on_error not in ON_ERROR:
            raise ValueError(f"on_error must be one of {ON_ERROR}, got {self.on_error!r}")


class FeedbackEpisode:
    """One trajectory's episode: an `EpisodeState`, each turn posted whole to `/feedback` (async).

    Args:
        client: The client to post with (shared by the episodes of one event loop).
        env: Environment name.
        task_id: Task id.
        settings: Stop rule and scoring settings.
        errors: Where refused episodes are counted and (once per code) logged.
    """

    def __init__(
        self, client: AsyncClient, env: str, task_id: str, settings: FeedbackSettings, errors: ItemErrorLog
    ) -> None:
        if task_id is None or not str(task_id).strip():
            raise ValueError("no task id: give extra_info['task_id'] or reward_model.ground_truth")
        self.client = client
        self.env = env
        self.task_id = str(task_id)
        self.settings = settings
        self.state = EpisodeState(settings.max_attempts)
        self.error = ""  # why the service could not score the episode ("" when it did)
        self._errors = errors

    @property
    def attempts(self) -> list[str]:
        """The completions sent so far, first first."""
        return [a["completion"] for a in self.state.attempts]

    @property
    def feedback(self) -> list[str]:
        """The text each answered attempt got, in order."""
        return [answer.text for answer in self.state.answers]

    @property
    def last(self) -> Feedback | None:
        """The latest answer: it carries the episode reward so far."""
        return self.state.answers[-1] if self.state.answers else None

    @property
    def done(self) -> bool:
        """No further attempt will be taken."""
        return self.state.over

    async def attempt(self, completion: str) -> Turn:
        """Record the policy's response as the next attempt and post the whole episode.

        Any text is an attempt: one with no usable `<action>` gets the service's zero-score breakdown
        and feedback saying why, like any other.

        Raises:
            RuntimeError: The episode is already over.
            ServiceUnavailableError: An outage, unless `on_error="zero"`.
            HTTPStatusError: The service refused the settings (e.g. an unknown expert).
        """
        attempts = self.state.send({"completion": completion})
        s = self.settings
        try:
            answer = await self.client.feedback(
                self.env,
                self.task_id,
                attempts,
                expert=s.expert,
                expert_split=s.expert_split,
                reward=s.reward,
                discount=s.discount,
                frames=False,  # text feedback only: the key frames are not put into the policy's context
            )
        except VaoraError as exc:
            return self._refused(exc)
        self.state.answered(answer)
        turn_score = answer.reward.score if answer.reward else 0.0
        return Turn(text=answer.text, score=turn_score, done=self.done)

    @property
    def score(self) -> float:
        """The episode reward (`/feedback`'s `episode.score`); 0.0 before any answer or when refused."""
        return float(self._episode().get("score", 0.0))

    def summary(self) -> dict[str, float | int | bool | str]:
        """`EPISODE_KEYS`: the episode reward's components, how it ended, and `error`."""
        episode = self._episode()
        return {
            "score": float(episode.get("score", 0.0)),
            "gated": float(episode.get("gated", 0.0)),
            "grounding": float(episode.get("grounding", 0.0)),
            "solved": bool(episode.get("solved", False)),
            "attempts": len(self.state.attempts),
            "ended_at": int(episode.get("ended_at", len(self.state.attempts) - 1)),
            "error": self.error,
        }

    def _episode(self) -> Mapping[str, Any]:
        return self.state.episode or {}

    def _refused(self, exc: VaoraError) -> Turn:
        if is_outage(exc):
            if self.settings.on_error == "raise":
                raise outage(exc, 1, "end such episodes with 0.0 with on_error: zero") from exc
            self.error = f"{type(exc).__name__}: {exc.message}"
        elif episode_refused(exc):
            code = getattr(exc, "code", None) or getattr(exc, "status_code", "")
            self.error = f"HTTPStatusError[{code}]: {exc.message}"
            self._errors.record(ItemError(exc.message, index=0, code=getattr(exc, "code", None),
                                          field=getattr(exc, "field", None)))
        else:
            raise exc  # a wrong setting: every episode would fail the same way
        self.state.failed(exc)
        return Turn(
            text=f"The reward service could not score this attempt: {exc.message}", score=0.0, done=True
        )
