"""HTTP models of `POST /feedback` (multi-turn): the episode so far in, the latest attempt's feedback out."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from service.http.schemas.requests import (
    COMPLETION_EXAMPLE,
    ActionValues,
    Expert,
    ExpertSplit,
    Name,
    Reward,
    RewardConfigIn,
    TaskId,
    StrictIn,
)
from service.http.schemas.responses import OutcomeOut, RewardOut
from service.vaora.episode import DEFAULT_DISCOUNT

# Each attempt costs a rollout (cached when re-sent) and the latest one a replay with frames: 16
# attempts bound an item's cost like a 16-item reward batch.
MAX_ATTEMPTS = 16
FEEDBACK_EXAMPLE = {"env": "phyre", "task_id": "00000:000", "expert": "sim",
                    "attempts": [{"action": [80, 120, 12], "action_space": "pixel"},
                                 {"completion": COMPLETION_EXAMPLE}]}


class AttemptIn(StrictIn):
    """One attempt: a completion (scored like a `/reward` item) or a bare action, never both."""

    completion: str | None = None
    action: ActionValues | None = None
    action_space: Name | None = None
    tool: Name | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> AttemptIn:
        if (self.completion is None) == (self.action is None):
            raise ValueError("give completion (scored, its <action> is played) or action, not both")
        if self.completion is not None and self.action_space is not None:
            raise ValueError("action_space: only with a bare action (a completion's action is in pixels)")
        return self


class EpisodeOptionsIn(StrictIn):
    """How an episode's attempts are scored and shown: shared by `/feedback` items and the stateful
    episodes of the protocol adapters (`service.http.episodes`), which pass them on to `/feedback`."""

    expert: Expert | None = None
    expert_split: ExpertSplit | None = None
    reward: Reward | None = None
    config: RewardConfigIn | None = None
    discount: Annotated[float, Field(gt=0, le=1)] = DEFAULT_DISCOUNT
    frames: bool = True


class FeedbackItemIn(EpisodeOptionsIn):
    """An episode so far: its task, its attempts in order; the last attempt is fed back."""

    model_config = ConfigDict(json_schema_extra={"examples": [FEEDBACK_EXAMPLE]})

    env: Name = "phyre"
    task_id: TaskId
    attempts: Annotated[list[AttemptIn], Field(min_length=1, max_length=MAX_ATTEMPTS)]


class KeyFrameOut(BaseModel):
    """A moment of the rollout as a 256x256 PNG, base64."""

    name: str
    step: int
    png: str


class EpisodeOut(BaseModel):
    """The episode's reward (docs/feedback.md): present when every attempt is a completion."""

    gated: float
    grounding: float
    score: float
    ended_at: int
    solved: bool
    turns_scored: int
    discount: float


class FeedbackOut(BaseModel):
    """The latest attempt's feedback: text, key frames, outcome, its breakdown and the episode reward."""

    model_config = ConfigDict(extra="allow")

    env: str
    task_id: str
    turn: int
    text: str
    frames: list[KeyFrameOut]
    status: str | None
    outcome: OutcomeOut | None
    reward: RewardOut | dict[str, Any] | None
    episode: EpisodeOut | None
    action_space: str  # the space the latest attempt's action was read in


class FeedbackBatchOut(BaseModel):
    """One entry per item, in order: a feedback or `{"error": ...}`."""

    results: list[dict[str, Any]]
