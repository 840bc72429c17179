"""HTTP answer models: what every endpoint sends back (documented in OpenAPI)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, WithJsonSchema

REF_TEMPLATE = "#/components/schemas/{model}"


class ErrorOut(BaseModel):
    """Why a request or item failed."""

    code: str
    field: str
    message: str
    status: int


class ErrorEnvelope(BaseModel):
    """The body of every 4xx/5xx, and a failed batch item."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "error": {
                        "code": "unknown_task",
                        "field": "task_id",
                        "message": "unknown PHYRE task_id 'x'",
                        "status": 404,
                    }
                }
            ]
        }
    )

    error: ErrorOut


class OutcomeOut(BaseModel):
    """An outcome (docs/outcome.md); `status` repeats `action_status`."""

    model_config = ConfigDict(extra="allow")

    env: str
    task_id: str | None
    status: str | None
    action_status: str | None
    invalid_reason: str | None
    steps: int
    objects: list[dict[str, Any]]
    action: dict[str, Any] | None
    events: list[dict[str, Any]]
    placements: list[dict[str, Any]]
    first_contact_index: int | None


def _entries_of(model: str) -> Any:
    """`list[dict]` at run time (entries come from workers as JSON), documented as `model | ErrorEnvelope`."""
    schema = {
        "type": "array",
        "items": {
            "anyOf": [
                {"$ref": REF_TEMPLATE.format(model=model)},
                {"$ref": REF_TEMPLATE.format(model="ErrorEnvelope")},
            ]
        },
    }
    return Annotated[list[dict[str, Any]], WithJsonSchema(schema)]


class SimulateBatchOut(BaseModel):
    """One entry per item, in order: an outcome or `{"error": ...}`."""

    results: _entries_of("OutcomeOut")


class RewardOut(BaseModel):
    """The reward breakdown (docs/reward.md) plus the outcome's status and the expert that gave p."""

    model_config = ConfigDict(extra="allow")

    gated: float
    grounding: float
    placement: float
    collision: float
    p_success: float
    success: bool
    format_ok: bool
    action: list[float] | None
    score: float
    details: dict[str, Any]
    reward: str  # the preset that made gated and grounding
    r_grounding: float  # r_G as measured, whatever the preset
    reward_version: str
    status: str | None
    invalid_reason: str | None
    expert: str
    expert_split: str | None = None  # which shipped learned expert, when expert is "dqn" or "hybrid"


class RewardBatchOut(BaseModel):
    """One entry per item, in order: a breakdown or `{"error": ...}`."""

    results: _entries_of("RewardOut")


class RankedActionOut(BaseModel):
    """One of the top k."""

    index: int
    action: list[float]
    p_success: float


class DqnOut(BaseModel):
    """p_success per action, in order; `top_k` when asked."""

    env: str
    task_id: str
    action_space: str
    expert: str
    expert_split: str | None = None  # which shipped learned expert, when expert is "dqn" or "hybrid"
    p_success: list[float]
    top_k: list[RankedActionOut] | None = None


class GetRewardOut(BaseModel):
    """OpenRLHF's answer: `rewards` (= score), `scores` (= score), and every component in `extra_logs`."""

    rewards: list[float]
    scores: list[float]
    extra_logs: dict[str, list[float | None]]
    errors: list[ErrorOut | None]


class TaskListOut(BaseModel):
    """Task ids of an env (or of one split)."""

    env: str
    split: str | None
    splits: list[str]
    count: int
    task_ids: list[str]


class TaskOut(BaseModel):
    """One task: its objects (image pixels), goal, description and links."""

    env: str
    task_id: str
    description: str
    goal: dict[str, Any]
    objects: list[dict[str, Any]]
    action_spaces: list[str]
    image: str
    prompt: str


class PromptOut(BaseModel):
    """The appendix prompt for the task; `<image>` marks where `image` goes."""

    env: str
    task_id: str
    prompt: str
    image: str
    image_url: str


class HealthOut(BaseModel):
    """Liveness."""

    status: Literal["ok"]


class WorkerOut(BaseModel):
    """One worker slot."""

    slot: int
    pid: int | None
    ready: bool
    busy: bool
    items_done: int
    last_error: str | None
    busy_s: float  # how long its current item has run (0 when idle)
    stuck: bool  # busy past half the item timeout


class ReadyOut(BaseModel):
    """Readiness: each check and why it fails; `status` is `degraded` while a worker is stuck."""

    ready: bool
    status: Literal["ok", "degraded", "not_ready"]
    checks: dict[str, bool]
    reasons: list[str]
    workers: list[WorkerOut]
    tasks: dict[str, int]
    expert: dict[str, str]
    queued: int
    in_flight: int


class LimitsOut(BaseModel):
    """The server's request limits, named as their settings (`VAORA_<NAME>`), for size-aware clients."""

    model_config = ConfigDict(extra="allow")

    max_body_bytes: int
    max_batch_items: int
    max_completion_chars: int
    max_dqn_actions: int
    max_rollouts_per_request: int
    max_mc_rollouts: int
    max_action_values: int
    max_outcome_objects: int
    max_objects_per_name: int
    max_outcome_events: int
    max_magnitude: float
    queue_limit: int
    item_timeout_s: float
    chunk_items: int
    expert: str
    expert_split: str
    reward: str
    mc_k: int
    mc_sigma: float
    hybrid_k: int
    hybrid_prior: float
