"""What the client sends and what it returns: frozen value objects, decoded from JSON in `_decode`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "COMPONENTS",
    "DQNResult",
    "Outcome",
    "OutcomeRewardItem",
    "Prompt",
    "REWARD_PRESETS",
    "RankedAction",
    "Readiness",
    "RemoteRewards",
    "RewardBreakdown",
    "RewardItem",
    "ServerLimits",
    "SimulateItem",
    "TaskInfo",
]

# The numeric reward components, in the order of the breakdown (docs/reward.md).
COMPONENTS = ("gated", "grounding", "placement", "collision", "p_success", "success", "format_ok", "score")
# The reward presets the service offers (docs/reward.md "Presets"): the paper's method, its ablations and
# its baselines. The client passes the name through; the server refuses an unknown one, naming these.
REWARD_PRESETS = ("vaora", "vaora-rg-rp", "vaora-rg-rc", "vaora-rg", "eg", "binary")


def _drop_none(payload: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in payload.items() if value is not None}


@dataclass(frozen=True, slots=True)
class SimulateItem:
    """One `/simulate` item.

    Args:
        env: Environment name (`phyre`, `vtools`).
        task_id: Task id within the environment.
        action: The action, e.g. PHYRE's `[x, y, r]`.
        action_space: How to read `action`, always said (a pixel action read as normalised is silently
            INVALID): PHYRE `normalized` ([0, 1]^3) or `pixel` (the 256x256 prompt image, y down);
            Virtual Tools `world` (600x600, y up) or `pixel`.
        tool: The Virtual Tools tool (`obj1`, `obj2`, `obj3`); None on PHYRE.
    """

    env: str
    task_id: str
    action: Sequence[float] | Mapping[str, Any]
    action_space: str
    tool: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The request body of this item."""
        action = dict(self.action) if isinstance(self.action, Mapping) else list(self.action)
        return _drop_none(
            {
                "env": self.env,
                "task_id": self.task_id,
                "action": action,
                "action_space": self.action_space,
                "tool": self.tool,
            }
        )


@dataclass(frozen=True, slots=True)
class RewardItem:
    """One `/reward` item scored by the service's own simulation and expert.

    Args:
        env: Environment name.
        task_id: Task id.
        completion: The model's full text.
        expert: `dqn`, `mc`, `hybrid`, `sim` or `none`; the service's default when None.
        config: Reward configuration overrides; the service's defaults when None.
        expert_split: Which shipped learned expert (`full`, `cross1`, `cross2`, `cross3`); the
            service's default when None.
        reward: The reward preset (one of `REWARD_PRESETS`); the service's default when None.
    """

    env: str
    task_id: str
    completion: str
    expert: str | None = None
    config: Mapping[str, Any] | None = None
    expert_split: str | None = None
    reward: str | None = None

    def __post_init__(self) -> None:
        if self.task_id is None or not str(self.task_id).strip():
            raise ValueError(f"task_id must name a task, got {self.task_id!r}")

    def to_json(self) -> dict[str, Any]:
        """The request body of this item."""
        return _drop_none(
            {
                "env": self.env,
                "task_id": self.task_id,
                "completion": self.completion,
                "expert": self.expert,
                "expert_split": self.expert_split,
                "reward": self.reward,
                "config": None if self.config is None else dict(self.config),
            }
        )


@dataclass(frozen=True, slots=True)
class OutcomeRewardItem:
    """One `/reward` item scored against the caller's own outcome, with no simulation.

    Args:
        outcome: The outcome JSON (docs/outcome.md).
        completion: The model's full text.
        config: Reward configuration overrides.
        reward: The reward preset (one of `REWARD_PRESETS`); the service's default when None.
    """

    outcome: Mapping[str, Any]
    completion: str
    config: Mapping[str, Any] | None = None
    reward: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The request body of this item."""
        return _drop_none(
            {
                "outcome": dict(self.outcome),
                "completion": self.completion,
                "reward": self.reward,
                "config": None if self.config is None else dict(self.config),
            }
        )


@dataclass(frozen=True, slots=True)
class RewardBreakdown:
    """The VAORA reward of one completion.

    `gated` = p·(1 + r_P + r_C) and `grounding` = r_G are the two GDPO rewards; `score` = gated +
    grounding. Missing numeric fields decode as 0.0 (see API_ASSUMPTIONS.md).
    """

    gated: float
    grounding: float
    placement: float
    collision: float
    p_success: float
    success: bool
    format_ok: bool
    score: float
    action: Any = None
    details: Any = None
    reward_version: str | None = None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def component(self, name: str) -> float:
        """One numeric component by name (one of `COMPONENTS`), as a float."""
        if name not in COMPONENTS:
            raise KeyError(f"unknown component {name!r}; known: {', '.join(COMPONENTS)}")
        return float(getattr(self, name))

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, as the service sent it."""
        return (
            dict(self.raw)
            if self.raw
            else {name: getattr(self, name) for name in (*COMPONENTS, "action", "details", "reward_version")}
        )


@dataclass(frozen=True, slots=True)
class ServerLimits:
    """The request limits a server advertises at `GET /limits`; the defaults stand in when it has none.

    The fallback body limit is below the server's own default (16 MiB) so that a server started with a
    smaller `VAORA_MAX_BODY_BYTES` is still met; a 413 makes the client cut the request in two anyway.

    Args:
        max_body_bytes: Largest request body in bytes.
        max_batch_items: Most items in one batch request.
        advertised: True when the server sent them, False for the built-in defaults.
        raw: Everything the server sent (other limits, e.g. `max_completion_chars`).
    """

    max_body_bytes: int = 1_000_000
    max_batch_items: int = 4096
    advertised: bool = False
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)


@dataclass(frozen=True, slots=True)
class FeedbackItem:
    """One `/feedback` episode (multi-turn): its task and attempts so far; the last one is fed back.

    Args:
        env: Environment name.
        task_id: Task id.
        attempts: Each `{"completion": text}` or `{"action": [...], "action_space": ..., "tool"?: ...}`,
            first attempt first.
        expert: Who gives p (as for `RewardItem`).
        expert_split: Which shipped learned expert.
        reward: The reward preset.
        discount: The episode reward's factor per extra attempt; the service's default (0.8) when None.
        frames: Ask for the key frames (PNG, base64).
    """

    env: str
    task_id: str
    attempts: Sequence[Mapping[str, Any]]
    expert: str | None = None
    expert_split: str | None = None
    reward: str | None = None
    discount: float | None = None
    frames: bool = True

    def __post_init__(self) -> None:
        if self.task_id is None or not str(self.task_id).strip():
            raise ValueError(f"task_id must name a task, got {self.task_id!r}")

    def to_json(self) -> dict[str, Any]:
        """The request body of this item."""
        return _drop_none(
            {
                "env": self.env,
                "task_id": self.task_id,
                "attempts": [dict(a) for a in self.attempts],
                "expert": self.expert,
                "expert_split": self.expert_split,
                "reward": self.reward,
                "discount": self.discount,
                "frames": self.frames,
            }
        )


@dataclass(frozen=True, slots=True)
class Feedback:
    """A `/feedback` answer: what the latest attempt did, its reward and the episode's.

    `reward` is the latest attempt's breakdown (None for a bare action); `episode` the episode reward
    (`gated`, `grounding`, `score`, `ended_at`, `solved`, ...) when every attempt is a completion.
    """

    turn: int
    text: str
    status: str | None
    frames: tuple[Mapping[str, Any], ...]
    reward: RewardBreakdown | None
    episode: Mapping[str, Any] | None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)


@dataclass(frozen=True, slots=True)
class Outcome:
    """A `/simulate` answer. `raw` is the outcome JSON (docs/outcome.md); the rest are shortcuts."""

    status: str | None
    invalid_reason: str | None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def solved(self) -> bool:
        """True when the action solved the task."""
        return self.status == "SOLVED"


@dataclass(frozen=True, slots=True)
class RankedAction:
    """One of a `/dqn` top-k: the action and its success probability."""

    action: tuple[float, ...]
    p_success: float


@dataclass(frozen=True, slots=True)
class DQNResult:
    """A `/dqn` answer: p per action in input order, and the top-k when asked."""

    p_success: tuple[float, ...]
    top_k: tuple[RankedAction, ...] = ()


@dataclass(frozen=True, slots=True)
class TaskInfo:
    """A `/tasks/{env}/{task_id}` answer."""

    env: str
    task_id: str
    description: str | None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)
    tools: tuple[str, ...] = ()  # Virtual Tools: the task's tools, the first the default; () for PHYRE


@dataclass(frozen=True, slots=True)
class Prompt:
    """A `/tasks/{env}/{task_id}/prompt` answer: the appendix prompt and where its image lives."""

    env: str
    task_id: str
    text: str
    image_url: str | None = None
    tool: str | None = None  # Virtual Tools: the tool whose shape the prompt describes


@dataclass(frozen=True, slots=True)
class Readiness:
    """A `/healthz` or `/readyz` answer. `ok` is False for any non-2xx answer."""

    ok: bool
    status_code: int
    detail: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class RemoteRewards:
    """A `/get_reward` answer in OpenRLHF's remote reward-model shape."""

    rewards: tuple[float, ...]
    scores: tuple[float, ...]
    extra_logs: Mapping[str, Any] = field(default_factory=dict)
