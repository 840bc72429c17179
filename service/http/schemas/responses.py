"""HTTP answer models: what every endpoint sends back (documented in OpenAPI)."""

from __future__ import annotations

from dataclasses import fields
from typing import Annotated, Any, Literal, get_type_hints

from pydantic import BaseModel, ConfigDict, WithJsonSchema, create_model

from service.http.limits import Limits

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
    action_space: str | None = None  # the space the action was read in, when an action was read
    action_space_hint: str | None = None  # an out_of_range action that is in range in the other space
    engine: str | None = None  # the physics engine that ran it (null for a caller's outcome)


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
    action_space: str  # the space the action was read in (a completion's <action>: "pixel")
    action_space_hint: str | None = None  # an out_of_range action that is in range in the other space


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
    tools: list[dict[str, str]] | None = None  # Virtual Tools: [{name, shape}], the first the default
    default_tool: str | None = None  # the tool a route uses when an item names none
    question: dict[str, Any] | None = None  # CRAFT: question, category, template_id, answer, prompt_text


class PromptOut(BaseModel):
    """The appendix prompt for the task; `<image>` marks where `image` goes."""

    env: str
    task_id: str
    prompt: str
    image: str
    image_url: str
    tool: str | None = None  # Virtual Tools: the tool whose shape the prompt describes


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
    engines: dict[str, str]  # the physics engine each env runs on (e.g. phyre: native or pybox2d)
    expert: dict[str, str]
    queued: int
    in_flight: int


class ExpertOut(BaseModel):
    """A registered expert as a client sees it (`service.registry.experts.ExpertKind.describe`)."""

    help: str
    model: bool  # p comes from a model of the task (else from the item's own outcome)
    learned: bool  # it reads the shipped learned expert of `expert_split`
    envs: list[str] | None  # the envs it covers (null: every one)
    settings: list[str]  # the settings it is built from
    rollouts_setting: str | None  # the setting that says its rollouts per action (its cost)


class _Choices(BaseModel):
    """The registered choices `GET /limits` publishes beside the limits (`service.registry.catalog`)."""

    model_config = ConfigDict(extra="allow")

    experts: dict[str, ExpertOut] = {}
    expert_splits: list[str] = []  # the shipped checkpoints
    expert_split_names: list[str] = []  # every name `expert_split` takes (a split or a side of one)
    presets: list[str] = []
    default_preset: str = ""
    envs: list[str] = []


# The limits' fields are `service.http.limits.Limits`'s (named as their settings), typed once there.
LimitsOut = create_model(
    "LimitsOut",
    __base__=_Choices,
    __doc__="The server's request limits, named as their settings (`VAORA_<NAME>`), and its registered choices.",
    **{field.name: (hints[field.name], ...) for hints in [get_type_hints(Limits)] for field in fields(Limits)},
)
