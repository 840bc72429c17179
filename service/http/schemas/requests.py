"""HTTP request models: strict (no coercion, unknown fields refused), every number bounded.

The conversion of an item into a job is `service.http.edge`'s; the caller's outcome becomes the scene-model
dataclasses here, once (`OutcomeIn.to_outcome`).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from service.http.limits import (  # noqa: E402  (the bounds of every number below)
    MAX_ACTION_VALUES,
    MAX_MAGNITUDE,
    MAX_OBJECTS_PER_NAME,
    MAX_OUTCOME_EVENTS,
    MAX_OUTCOME_OBJECTS,
)
from service.registry import experts
from service.registry.splits import SPLIT_NAMES
from service.vaora.craft import CRAFT_PRESETS
from service.vaora.presets import REWARD_PRESETS
from sim.outcome import Action, Event, Outcome, Placement, SceneObject, SimulationStatus

MAX_INDEX = 100_000  # object indices, steps and contact indices of a caller's outcome
MAX_TOP_K = 100_000

Finite = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)]
Size = Annotated[float, Field(allow_inf_nan=False, ge=0, le=MAX_MAGNITUDE)]
Index = Annotated[int, Field(ge=0, le=MAX_INDEX)]
Name = Annotated[str, Field(min_length=1, max_length=64)]
TaskId = Annotated[str, Field(min_length=1, max_length=128)]
Label = Annotated[str, Field(max_length=64)]
# The registries' names (`service.registry`): every expert; those with a model (what `/dqn` asks); the
# learned expert's splits and the sides of a paper split that name them (`service.registry.splits`).
Expert = Literal[experts.names()]  # type: ignore[valid-type]
ModelExpert = Literal[experts.model_names()]  # type: ignore[valid-type]
ExpertSplit = Literal[SPLIT_NAMES]  # type: ignore[valid-type]
# service.vaora.presets; env craft takes service.vaora.craft's presets (the edge checks which env takes which)
Reward = Literal[REWARD_PRESETS + tuple(CRAFT_PRESETS)]  # type: ignore[valid-type]
ActionValues = Annotated[list[Finite], Field(min_length=1, max_length=MAX_ACTION_VALUES)]
# /simulate: an env without actions (CRAFT replays its video) takes `[]`; the others refuse it (422).
SimulateActionValues = Annotated[list[Finite], Field(max_length=MAX_ACTION_VALUES)]

SIMULATE_EXAMPLE = {
    "env": "phyre",
    "task_id": "00000:000",
    "action": [0.5, 0.5, 0.5],
    "action_space": "normalized",
}
COMPLETION_EXAMPLE = (
    "<scene_reasoning>The green ball rests left of the blue ball.</scene_reasoning>\n"
    "<scene_answer>\n[GREEN BALL] is at [BOTTOM] [90, 196] with size [15].\n"
    "[BLUE BALL] is at [BOTTOM-RIGHT] [192, 188] with size [31].\n</scene_answer>\n"
    "<causal_actions_reasoning>Drop the red ball onto the green ball.</causal_actions_reasoning>\n"
    "<causal_actions_answer>\n[RED BALL] will PUSH the [GREEN BALL] to the RIGHT at [90, 181].\n"
    "</causal_actions_answer>\n<placement_reasoning>Above the green ball.</placement_reasoning>\n"
    "<placement_answer>\n[RED BALL] is located at the [TOP-LEFT] of the [GREEN BALL].\n</placement_answer>\n"
    "<action>\n[80, 120, 12]\n</action>"
)
REWARD_EXAMPLE = {"env": "phyre", "task_id": "00000:000", "completion": COMPLETION_EXAMPLE, "expert": "sim"}


class StrictIn(BaseModel):
    """The base of every request body: unknown fields, coercion, NaN/inf refused; frozen once parsed."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class SimulateItemIn(StrictIn):
    """One action to simulate. `action_space` defaults to the env's first (PHYRE: normalized)."""

    model_config = ConfigDict(json_schema_extra={"examples": [SIMULATE_EXAMPLE]})

    env: Name = "phyre"
    task_id: TaskId
    action: SimulateActionValues = []
    action_space: Name | None = None
    tool: Name | None = None
    render: Literal["gif"] | None = None


class RewardConfigIn(StrictIn):
    """Overrides of `service.vaora.RewardConfig` (docs/reward.md); omitted fields keep the defaults."""

    w_grounding: Annotated[float, Field(ge=0, le=1000)] | None = None
    w_collision: Annotated[float, Field(ge=0, le=1000)] | None = None
    w_placement: Annotated[float, Field(ge=0, le=1000)] | None = None
    p_grounding: Annotated[float, Field(ge=0, le=1000)] | None = None
    p_collision: Annotated[float, Field(ge=0, le=1000)] | None = None
    p_placement: Annotated[float, Field(ge=0, le=1000)] | None = None
    max_collision_lines: Annotated[int, Field(ge=0, le=1000)] | None = None
    max_placement_lines: Annotated[int, Field(ge=0, le=1000)] | None = None
    max_completion_chars: Annotated[int, Field(ge=1, le=100_000_000)] | None = None


class ObjectIn(StrictIn):
    """An outcome object, image pixels."""

    name: Name
    x: Finite
    y: Finite
    size: Size
    bbox: Annotated[list[Finite], Field(min_length=4, max_length=4)] | None = None
    label: Label | None = None
    index: Index | None = None

    def to_object(self) -> SceneObject:
        """The scene-model object; a missing bbox is the square of the object's size."""
        half = self.size / 2
        bbox = self.bbox or (self.x - half, self.y - half, self.x + half, self.y + half)
        x0, y0, x1, y1 = bbox
        return SceneObject(self.name.upper(), self.x, self.y, self.size, (x0, y0, x1, y1),
                           self.label or "", self.index)


class ActionIn(StrictIn):
    """The executed action, image pixels."""

    x: Finite
    y: Finite
    r: Size = 0.0
    tool: Name | None = None


class EventIn(StrictIn):
    """A collision or chain event."""

    subject: Name
    target: Name
    point: Annotated[list[Finite], Field(min_length=2, max_length=2)]
    direction: Label | None = None
    rotation: Label | None = None
    target_index: Index | None = None
    step: Annotated[int, Field(ge=0, le=10 * MAX_INDEX)] | None = None
    static: bool | None = None
    motion: Annotated[list[Finite], Field(min_length=2, max_length=2)] | None = None
    templates: Annotated[list[Label], Field(max_length=8)] | None = None
    directions: Annotated[list[Label], Field(max_length=4)] | None = None
    # Written by `/simulate` for readers (the prompt's verbs of `templates`); accepted so an outcome posts
    # back as it came, never read: the verbs follow from the templates (docs/outcome.md).
    verbs: Annotated[list[Label], Field(max_length=16)] | None = None


class PlacementIn(StrictIn):
    """Where the action object sits relative to a reference."""

    reference: Name
    label: Label
    index: Index | None = None


class OutcomeIn(StrictIn):
    """A caller's own outcome (docs/outcome.md); `p_success` is the gate unless `expert` is given."""

    env: Name = "phyre"
    task_id: TaskId | None = None
    objects: Annotated[list[ObjectIn], Field(max_length=MAX_OUTCOME_OBJECTS)] = []
    action: ActionIn | None = None
    action_status: Literal["SOLVED", "NOT_SOLVED", "INVALID"] | None = None
    status: Literal["SOLVED", "NOT_SOLVED", "INVALID"] | None = None  # as /simulate answers it
    invalid_reason: Label | None = None
    steps: Annotated[int, Field(ge=0, le=10 * MAX_INDEX)] = 0
    events: Annotated[list[EventIn], Field(max_length=MAX_OUTCOME_EVENTS)] = []
    placements: Annotated[list[PlacementIn], Field(max_length=MAX_OUTCOME_OBJECTS + 1)] = []
    first_contact_index: Index | None = None
    p_success: Annotated[float, Field(ge=0, le=1)] | None = None
    # What /simulate adds to an outcome (the space it read, a hint, the engine), accepted so that its
    # answer can be posted back as it came; none is read.
    action_space: Name | None = None
    action_space_hint: Annotated[str, Field(max_length=1000)] | None = None
    engine: Name | None = None  # the engine that ran it (also /simulate's), not read

    @model_validator(mode="after")
    def _bounded_cost(self) -> OutcomeIn:
        counts: dict[str, int] = {}
        for obj in self.objects:
            counts[obj.name.upper()] = counts.get(obj.name.upper(), 0) + 1
        crowded = [name for name, n in counts.items() if n > MAX_OBJECTS_PER_NAME]
        if crowded:
            raise ValueError(
                f"{counts[crowded[0]]} objects named {crowded[0][:64]!r}, at most {MAX_OBJECTS_PER_NAME} "
                f"of one name"
            )
        if self.status and self.action_status and self.status != self.action_status:
            raise ValueError("status and action_status disagree (give one)")
        return self

    def to_outcome(self) -> Outcome:
        """The scene-model Outcome (`sim.outcome`), built once at the edge."""
        status = self.action_status or self.status
        action = self.action
        return Outcome(
            env=self.env,
            task_id=self.task_id,
            objects=tuple(obj.to_object() for obj in self.objects),
            action=None if action is None else Action(action.x, action.y, action.r, action.tool),
            status=None if status is None else SimulationStatus[status],
            invalid_reason=self.invalid_reason,
            steps=self.steps,
            events=tuple(
                Event(e.subject.upper(), e.target.upper(), (e.point[0], e.point[1]), e.direction,
                      e.rotation, e.target_index, e.step)
                for e in self.events
            ),
            placements=tuple(Placement(p.reference, p.label, p.index) for p in self.placements),
            first_contact_index=self.first_contact_index,
        )


class RewardItemIn(StrictIn):
    """One completion to score: with `task_id` (simulated by the service) or with the caller's `outcome`."""

    model_config = ConfigDict(json_schema_extra={"examples": [REWARD_EXAMPLE]})

    env: Name = "phyre"
    task_id: TaskId | None = None
    completion: str
    expert: Expert | None = None
    expert_split: ExpertSplit | None = None
    reward: Reward | None = None
    config: RewardConfigIn | None = None
    tool: Name | None = None
    outcome: OutcomeIn | None = None

    @model_validator(mode="after")
    def _one_source(self) -> RewardItemIn:
        if self.task_id is None and self.outcome is None:
            raise ValueError("give task_id (the service simulates) or outcome (your own)")
        return self


class DqnIn(StrictIn):
    """Many actions on one task; the expert's p_success for each, and optionally the best `top_k`."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "env": "phyre",
                    "task_id": "00000:000",
                    "actions": [[0.5, 0.5, 0.5], [0.3, 0.8, 0.2]],
                    "action_space": "normalized",
                    "top_k": 1,
                },
            ]
        }
    )

    env: Name = "phyre"
    task_id: TaskId
    actions: Annotated[list[Annotated[list[Finite], Field(min_length=3, max_length=3)]], Field(min_length=1)]
    action_space: Name | None = None
    top_k: Annotated[int, Field(ge=1, le=MAX_TOP_K)] | None = None
    expert: ModelExpert = experts.LEARNED
    expert_split: ExpertSplit | None = None


class GetRewardIn(StrictIn):
    """OpenRLHF's remote reward model request: `query` = prompt + response; the task in `labels`.

    A label is a task id (`"00000:000"`, env phyre), `"env/task_id"`, or an object
    `{"env", "task_id", "expert"?, "expert_split"?, "reward"?, "tool"?}` (also as a JSON string).
    """

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "query": ["<prompt text>" + COMPLETION_EXAMPLE],
                    "prompts": ["<prompt text>"],
                    "labels": ["00000:000"],
                },
            ]
        }
    )

    query: list[str]
    prompts: list[str] | None = None
    labels: list[str | dict[str, Any]] | None = None
