"""The pool's jobs: frozen, picklable, every decision about an item already made at the edge."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import orjson

class _Fields:
    """Pickled as (class, field values): the dataclass default for frozen slotted classes calls `fields()`
    for every object on both ends, a third of what a job or a result costs to cross the pipe."""

    __slots__ = ()

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return type(self), tuple(getattr(self, name) for name in self.__slots__)  # type: ignore[attr-defined]


# Numpy scalars and arrays as JSON numbers and lists; int keys as strings (as `json` and pydantic do).
JSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


@dataclass(frozen=True, slots=True)
class Encoded(_Fields):
    """A JSON value a worker encoded once: it crosses the pipe as bytes (a 2 KB outcome pickled as a
    dict costs the two processes ~60 us, as bytes ~5 us) and an HTTP answer or a JSONL line embeds it
    as it is (`orjson.Fragment`)."""

    raw: bytes

    @classmethod
    def of(cls, value: Any) -> Encoded:
        """`value` encoded (dicts, lists, tuples, numbers, strings, None, numpy values)."""
        return cls(orjson.dumps(value, option=JSON_OPTIONS))

    def decode(self) -> Any:
        """The value as Python objects again."""
        return orjson.loads(self.raw)


@dataclass(frozen=True, slots=True)
class Done(_Fields):
    """A finished item: its JSON value (a Python value, or `Encoded`), or image bytes, and what it cost."""

    value: Any
    rollouts: int = 0
    cache_hits: int = 0

    @property
    def data(self) -> Any:
        """The value as Python objects (an `Encoded` value decoded)."""
        return self.value.decode() if isinstance(self.value, Encoded) else self.value


@dataclass(frozen=True, slots=True)
class WorkerSpec:
    """What each worker preloads.

    Attributes:
        envs: environments whose tasks are loaded up front.
        expert_split: split of the shipped expert to load ("" to skip loading it).
        cache_size: outcomes kept per worker, keyed by (env, task, action, space, tool).
        cache_bytes: bytes those outcomes may take (`service.work.outcome_cache`).
        env_options: what each env is built with (`Settings.env_options`, e.g. its engine).
    """

    envs: tuple[str, ...]
    expert_split: str = "full"
    cache_size: int = 16_384
    cache_bytes: int = 64 * 1024 * 1024
    env_options: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()


@dataclass(frozen=True, slots=True)
class ExpertChoice(_Fields):
    """Which expert gives p, decided once at the edge.

    Attributes:
        name: a registered expert (`service.registry.experts.EXPERTS`), or `outcome` (the caller's p).
        split: the learned checkpoint (`full`, `cross1`...), for the experts that read one.
        options: the expert's settings at the edge, as (setting, value) pairs (e.g. `mc_k`).
    """

    name: str
    split: str | None = None
    options: tuple[tuple[str, float], ...] = ()

    def option(self, name: str) -> float:
        """The value of one of the expert's settings.

        Raises:
            KeyError: the expert was not given that setting.
        """
        return dict(self.options)[name]


@dataclass(frozen=True, slots=True)
class SimulateJob(_Fields):
    """Run one action and return its outcome JSON."""

    kind: ClassVar[str] = "simulate"
    env: str
    task_id: str
    action: tuple[float, ...]
    action_space: str | None = None
    tool: str | None = None


@dataclass(frozen=True, slots=True)
class RenderJob(_Fields):
    """Render a task's initial scene (PNG) or an action's rollout (GIF)."""

    kind: ClassVar[str] = "render"
    env: str
    task_id: str
    fmt: str  # "png" | "gif"
    action: tuple[float, ...] | None = None
    action_space: str | None = None
    tool: str | None = None


@dataclass(frozen=True, slots=True)
class RewardJob(_Fields):
    """Parse a completion, simulate its action (unless `outcome` is the caller's), gate with p, score.

    Attributes:
        completion: the model's text (parsed once, in the worker).
        config: `service.vaora.RewardConfig`.
        preset: the reward preset (`service.vaora.REWARD_PRESETS`).
        expert: who gives p.
        env: environment name.
        task_id: the task simulated; None with a caller's outcome that names none.
        tool: Virtual Tools tool of the action.
        outcome: the caller's outcome (`sim.outcome.Outcome`); None: the service simulates.
        p: the caller's p (with `expert.name == "outcome"`).
    """

    kind: ClassVar[str] = "reward"
    completion: str
    config: Any
    preset: str
    expert: ExpertChoice
    env: str = "phyre"
    task_id: str | None = None
    tool: str | None = None
    outcome: Any = None
    p: float | None = None


@dataclass(frozen=True, slots=True, eq=False)
class DqnJob(_Fields):
    """The expert's p_success for many actions (an N x 3 float array) on one task, optionally ranked."""

    kind: ClassVar[str] = "dqn"
    env: str
    task_id: str
    actions: np.ndarray
    action_space: str
    expert: ExpertChoice
    top_k: int | None = None


@dataclass(frozen=True, slots=True)
class Attempt(_Fields):
    """One attempt of a multi-turn episode: a completion (scored as a reward item) or a bare action.

    Attributes:
        reward: the completion's RewardJob (its action is read from the completion's `<action>`).
        action: a bare action, when the attempt is not a completion.
        action_space: the bare action's space (the env's first when None).
        tool: Virtual Tools tool of a bare action.
    """

    reward: RewardJob | None = None
    action: tuple[float, ...] | None = None
    action_space: str | None = None
    tool: str | None = None


@dataclass(frozen=True, slots=True)
class FeedbackJob(_Fields):
    """What the latest attempt of an episode did (text, key frames), its breakdown and the episode's reward.

    Attributes:
        env: environment name.
        task_id: the task every attempt played.
        attempts: the episode so far, first attempt first; the last is the one fed back.
        discount: the episode reward's factor per extra attempt.
        preset: the reward preset of every turn and of the episode.
        frames: include the key frames (PNG, base64).
    """

    kind: ClassVar[str] = "feedback"
    env: str
    task_id: str
    attempts: tuple[Attempt, ...]
    discount: float
    preset: str
    frames: bool = True
