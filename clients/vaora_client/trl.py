"""TRL adapter: picklable GRPOTrainer reward functions, one per component, sharing one HTTP call per step."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ._config import DEFAULT_MAX_BATCH_SIZE, RetryPolicy, Timeout, url_from_env
from ._failures import ItemErrorLog, is_outage, outage
from .client import Client
from .errors import ItemError, VaoraError
from .models import COMPONENTS, RewardBreakdown, RewardItem

__all__ = [
    "ITEM_ERRORS",
    "ServiceReward",
    "ServiceSettings",
    "reward_funcs",
    "vaora_collision",
    "vaora_format_ok",
    "vaora_gated",
    "vaora_grounding",
    "vaora_p_success",
    "vaora_placement",
    "vaora_score",
    "vaora_success",
]

STEP_CACHE_SIZE = (
    8  # batches remembered per process; TRL calls every reward function on the same step in turn
)
DEFAULT_ENV = "phyre"  # when the dataset has no `env` column
log = logging.getLogger(__name__)
ITEM_ERRORS = ItemErrorLog(log, "None")  # counts per error code of the samples the service refused


@dataclass(frozen=True, slots=True)
class ServiceSettings:
    """Where and how the reward functions reach the service. Hashable and picklable.

    Args:
        url: Service URL; `$VAORA_URL` (read in the process that scores), then http://127.0.0.1:8000.
        expert: `dqn`, `mc`, `hybrid`, `sim` or `none`; the service default when None.
        expert_split: Shipped learned expert (`full`, `cross1`-`cross3`); the service default when None.
        reward: Reward preset (`vaora`, `vaora-rg-rp`, `vaora-rg-rc`, `vaora-rg`, `eg`, `binary`); the
            service default when None.
        timeout_s: Read timeout per batch request.
        max_batch_size: Items per HTTP request at most (the server's advertised limits may cut it).
        task_id_column: Dataset column with the task id.
        env_column: Dataset column with the environment name (else `default_env`).
        default_env: Environment when the dataset has no env column.
        on_error: What an outage does (no answer, 5xx or 429 after retrying for `$VAORA_RETRY_TOTAL_S`,
            600 s by default): `"raise"` (the default) raises `ServiceUnavailableError` and stops
            training; None gives the step's samples None, which TRL masks out (NaN) of the loss.
    """

    url: str | None = None
    expert: str | None = None
    expert_split: str | None = None
    reward: str | None = None
    timeout_s: float = 120.0
    max_batch_size: int = DEFAULT_MAX_BATCH_SIZE
    task_id_column: str = "task_id"
    env_column: str = "env"
    default_env: str = DEFAULT_ENV
    on_error: str | None = "raise"

    def __post_init__(self) -> None:
        if self.on_error not in ("raise", None):
            raise ValueError(f'on_error must be "raise" or None, got {self.on_error!r}')


_lock = threading.Lock()
_clients: dict[tuple[int, str, ServiceSettings, RetryPolicy], Client] = {}
_steps: OrderedDict[tuple[ServiceSettings, str], list[RewardBreakdown | None]] = OrderedDict()


def _client(settings: ServiceSettings) -> Client:
    url = url_from_env(settings.url)
    retry = RetryPolicy()  # the outage budget as $VAORA_RETRY_TOTAL_S is now
    key = (os.getpid(), url, settings, retry)  # a forked worker gets its own pool
    with _lock:
        if key not in _clients:
            _clients[key] = Client(
                url,
                timeout=Timeout(read=settings.timeout_s),
                retry=retry,
                max_batch_size=settings.max_batch_size,
            )
        return _clients[key]


def completion_text(completion: Any) -> str:
    """The text of a TRL completion: a string, or the conversational `[{"role", "content"}]` form."""
    if isinstance(completion, str):
        return completion
    parts: list[str] = []
    for message in completion or ():
        content = message.get("content", "") if isinstance(message, dict) else message
        if isinstance(content, str):
            parts.append(content)
        else:  # multimodal content parts
            parts.extend(
                str(p.get("text", "")) for p in content if isinstance(p, dict) and p.get("type") == "text"
            )
    return "".join(parts)


def _score_step(settings: ServiceSettings, items: list[RewardItem]) -> list[RewardBreakdown | None]:
    """One batched call per distinct step, cached so the other components reuse it."""
    digest = hashlib.sha256(json.dumps([item.to_json() for item in items]).encode()).hexdigest()
    key = (settings, digest)
    with _lock:
        if key in _steps:
            _steps.move_to_end(key)
            return _steps[key]
    try:
        results = _client(settings).reward_batch(items)
    except VaoraError as exc:
        if not is_outage(exc):
            raise  # the whole request was refused (a wrong setting): fail loudly, not silently
        if settings.on_error is not None:
            raise outage(exc, len(items), "mask such steps with on_error=None") from exc
        log.warning("vaora service unavailable for a step of %d; those samples get None: %s", len(items), exc)
        scored: list[RewardBreakdown | None] = [None] * len(items)
    else:
        for error in (r for r in results if isinstance(r, ItemError)):
            ITEM_ERRORS.record(error)
        scored = [None if isinstance(r, ItemError) else r for r in results]
    with _lock:
        _steps[key] = scored
        while len(_steps) > STEP_CACHE_SIZE:
            _steps.popitem(last=False)
    return scored


class ServiceReward:
    """A GRPOTrainer reward function for one component of the VAORA breakdown, scored by the service
    (not `service.vaora.VaoraReward`, which scores in-process).

    `reward(prompts, completions, task_id=[...], env=[...], **columns)` returns one float per
    completion, or None where the service failed for it (TRL turns None into NaN and leaves the sample
    out instead of scoring it 0). Instances with the same settings share one batched request per step.

    Args:
        component: One of `COMPONENTS` (`gated`, `grounding`, `placement`, ...).
        settings: How to reach the service.
    """

    def __init__(self, component: str, settings: ServiceSettings = ServiceSettings()) -> None:
        if component not in COMPONENTS:
            raise ValueError(f"unknown component {component!r}; known: {', '.join(COMPONENTS)}")
        self.component = component
        self.settings = settings
        self.__name__ = f"vaora_{component}"

    def __repr__(self) -> str:
        return f"ServiceReward({self.component!r}, {self.settings!r})"

    def __call__(
        self, prompts: Sequence[Any], completions: Sequence[Any], **columns: Any
    ) -> list[float | None]:
        """Score a step; other TRL keywords (`completion_ids`, `trainer_state`, ...) are ignored."""
        settings = self.settings
        task_ids = columns.get(settings.task_id_column)
        if task_ids is None:
            raise ValueError(
                f"the dataset has no {settings.task_id_column!r} column (the task id of each prompt)"
            )
        envs = columns.get(settings.env_column) or [settings.default_env] * len(completions)
        missing = [i for i, task in enumerate(task_ids) if task is None or not str(task).strip()]
        if missing:
            raise ValueError(f"rows {missing[:10]} have no {settings.task_id_column!r} (the task id)")
        items = [
            RewardItem(
                env=str(env),
                task_id=str(task),
                completion=completion_text(completion),
                expert=settings.expert,
                expert_split=settings.expert_split,
                reward=settings.reward,
            )
            for env, task, completion in zip(envs, task_ids, completions, strict=True)
        ]
        scored = _score_step(settings, items)
        log_metric: Callable[[str, float], None] | None = columns.get("log_metric")
        if log_metric is not None and self.component == "gated":
            log_metric("vaora/failed_fraction", sum(r is None for r in scored) / max(1, len(scored)))
        return [None if r is None else r.component(self.component) for r in scored]


def reward_funcs(components: Sequence[str] = ("gated", "grounding"), **settings: Any) -> list[ServiceReward]:
    """Reward functions for `GRPOTrainer(reward_funcs=...)`, one per component, sharing one call per step.

    Args:
        components: Components in order (match `GRPOConfig.reward_weights`).
        **settings: `ServiceSettings` fields (url, expert, timeout_s, ...).
    """
    shared = ServiceSettings(**settings)
    return [ServiceReward(component, shared) for component in components]


vaora_gated = ServiceReward("gated")
vaora_grounding = ServiceReward("grounding")
vaora_placement = ServiceReward("placement")
vaora_collision = ServiceReward("collision")
vaora_p_success = ServiceReward("p_success")
vaora_success = ServiceReward("success")
vaora_format_ok = ServiceReward("format_ok")
vaora_score = ServiceReward("score")
