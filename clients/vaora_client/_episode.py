"""One multi-turn episode against the stateless `POST /feedback`: its attempts, the stop rule, its reward.

The service keeps no session, so the episode object is the only memory of what the policy tried: each
turn sends every attempt so far and reads back the feedback for the latest one and the episode reward
(docs/feedback.md). A trainer keeps one `FeedbackEpisode` in its per-trajectory state.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ._failures import ItemErrorLog, is_outage, outage
from .client import AsyncClient
from .errors import HTTPStatusError, ItemError, VaoraError
from .models import Feedback

MAX_ATTEMPTS = 16  # the most attempts one /feedback request may carry (docs/api.md)
ON_ERROR = ("raise", "zero")  # what an outage does: stop training, or end the episode with 0.0
# The keys of `FeedbackEpisode.summary()`, the same for every episode: verl stacks them across a batch.
EPISODE_KEYS = ("score", "gated", "grounding", "solved", "attempts", "ended_at", "error")
# A 4xx naming one of these fields is about this episode (its task, one attempt), not the settings:
# the episode scores 0.0 with the reason, as a refused sample does in the single-turn adapters.
EPISODE_FIELDS = ("env", "task_id", "attempts")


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
class EpisodeSettings:
    """How every episode of a run is scored and when it stops.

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
        if (
            isinstance(self.max_attempts, bool)
            or not isinstance(self.max_attempts, int)
            or not (1 <= self.max_attempts <= MAX_ATTEMPTS)
        ):
            raise ValueError(
                f"max_attempts must be an integer in 1..{MAX_ATTEMPTS}, got {self.max_attempts!r}"
            )
        if self.on_error not in ON_ERROR:
            raise ValueError(f"on_error must be one of {ON_ERROR}, got {self.on_error!r}")


class FeedbackEpisode:
    """One trajectory's episode: attempts so far, each turn posted whole to `/feedback`.

    Args:
        client: The client to post with (shared by the episodes of one event loop).
        env: Environment name.
        task_id: Task id.
        settings: Stop rule and scoring settings.
        errors: Where refused episodes are counted and (once per code) logged.
    """

    def __init__(
        self, client: AsyncClient, env: str, task_id: str, settings: EpisodeSettings, errors: ItemErrorLog
    ) -> None:
        if task_id is None or not str(task_id).strip():
            raise ValueError("no task id: give extra_info['task_id'] or reward_model.ground_truth")
        self.client = client
        self.env = env
        self.task_id = str(task_id)
        self.settings = settings
        self.attempts: list[str] = []
        self.feedback: list[str] = []  # the text each attempt got, in order
        self.last: Feedback | None = None  # the latest answer: it carries the episode reward so far
        self.error = ""  # why the service could not score the episode ("" when it did)
        self._errors = errors

    @property
    def done(self) -> bool:
        """No further attempt will be taken."""
        return bool(self.error) or self._solved() or len(self.attempts) >= self.settings.max_attempts

    async def attempt(self, completion: str) -> Turn:
        """Record the policy's response as the next attempt and post the whole episode.

        Any text is an attempt: one with no usable `<action>` gets the service's zero-score breakdown
        and feedback saying why, like any other.

        Raises:
            RuntimeError: The episode is already over.
            ServiceUnavailableError: An outage, unless `on_error="zero"`.
            HTTPStatusError: The service refused the settings (e.g. an unknown expert).
        """
        if self.done:
            raise RuntimeError("the episode is over; start a new one")
        self.attempts.append(completion)
        s = self.settings
        try:
            self.last = await self.client.feedback(
                self.env,
                self.task_id,
                [{"completion": text} for text in self.attempts],
                expert=s.expert,
                expert_split=s.expert_split,
                reward=s.reward,
                discount=s.discount,
                frames=False,  # text feedback only: the key frames are not put into the policy's context
            )
        except VaoraError as exc:
            return self._refused(exc)
        self.feedback.append(self.last.text)
        turn_score = self.last.reward.score if self.last.reward else 0.0
        return Turn(text=self.last.text, score=turn_score, done=self.done)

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
            "attempts": len(self.attempts),
            "ended_at": int(episode.get("ended_at", len(self.attempts) - 1)),
            "error": self.error,
        }

    def _episode(self) -> Mapping[str, Any]:
        if self.error or self.last is None or self.last.episode is None:
            return {}
        return self.last.episode

    def _solved(self) -> bool:
        return self.last is not None and self.last.reward is not None and self.last.reward.success

    def _refused(self, exc: VaoraError) -> Turn:
        if is_outage(exc):
            if self.settings.on_error == "raise":
                raise outage(exc, 1, "end such episodes with 0.0 with on_error: zero") from exc
            self.error = f"{type(exc).__name__}: {exc.message}"
        elif isinstance(exc, HTTPStatusError) and (exc.field or "").split(".")[0] in EPISODE_FIELDS:
            self.error = f"HTTPStatusError[{exc.code or exc.status_code}]: {exc.message}"
            self._errors.record(ItemError(exc.message, index=0, code=exc.code, field=exc.field))
        else:
            raise exc  # a wrong setting: every episode would fail the same way
        return Turn(
            text=f"The reward service could not score this attempt: {exc.message}", score=0.0, done=True
        )
