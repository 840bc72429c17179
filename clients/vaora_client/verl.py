"""verl adapter: an async `compute_score` for `reward.custom_reward_function` (verl 0.9 reward loop)."""

from __future__ import annotations

import asyncio
import logging
import weakref
from collections.abc import Mapping
from typing import Any

from ._coalesce import DEFAULT_LINGER_S, RewardCoalescer
from ._config import DEFAULT_MAX_BATCH_SIZE, RetryPolicy, Timeout, url_from_env
from ._failures import ItemErrorLog, is_outage, outage
from .client import AsyncClient
from .errors import ItemError, VaoraError
from .models import RewardItem

__all__ = [
    "GDPO_REWARD_KEYS",
    "ITEM_ERRORS",
    "ON_ERROR",
    "RESULT_KEYS",
    "compute_score",
    "task_of",
]

# Every result dict has exactly these keys (verl stacks each key across the batch into reward_extra_info).
RESULT_KEYS = (
    "score",
    "gated",
    "grounding",
    "placement",
    "collision",
    "p_success",
    "success",
    "format_ok",
    "error",
)
GDPO_REWARD_KEYS = ("gated", "grounding")  # algorithm.gdpo_reward_keys: the two GDPO rewards (docs/reward.md)
ON_ERROR = ("raise", "zero")  # what an outage does: stop training, or score the waiting samples 0.0
DEFAULT_ENV = "phyre"  # used when neither extra_info["env"] nor data_source ("vaora/<env>") names one
DATA_SOURCE_PREFIX = "vaora/"  # data_source written by `vaora-client dataset`

log = logging.getLogger(__name__)
ITEM_ERRORS = ItemErrorLog(log, "0.0")  # counts per error code of the samples the service refused

_COALESCERS: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, dict[tuple, RewardCoalescer]] = (
    weakref.WeakKeyDictionary()
)


def _coalescer(url: str, timeout_s: float | None, max_batch_size: int, linger_s: float) -> RewardCoalescer:
    loop = asyncio.get_running_loop()
    per_loop = _COALESCERS.setdefault(loop, {})
    retry = RetryPolicy()  # the outage budget as $VAORA_RETRY_TOTAL_S is now
    key = (url, timeout_s, max_batch_size, linger_s, retry)
    if key not in per_loop:
        timeout = Timeout(read=timeout_s) if timeout_s else Timeout()
        client = AsyncClient(url, timeout=timeout, retry=retry, max_batch_size=max_batch_size)
        per_loop[key] = RewardCoalescer(client, max_batch_size=max_batch_size, linger_s=linger_s)
    return per_loop[key]


def task_of(
    data_source: str, extra_info: Mapping[str, Any] | None, ground_truth: Any = None
) -> tuple[str, str]:
    """(env, task id) of a verl row: `extra_info["task_id"]` (else `ground_truth`), and `extra_info["env"]`,
    else `data_source` minus `vaora/`, else `phyre`.

    Raises:
        ValueError: No task id.
    """
    info = extra_info or {}
    task_id = info.get("task_id", ground_truth)
    if task_id is None or not str(task_id).strip():
        raise ValueError("no task id: give extra_info['task_id'] or reward_model.ground_truth")
    if info.get("env"):
        env = str(info["env"])
    elif data_source and str(data_source).startswith(DATA_SOURCE_PREFIX):
        env = str(data_source)[len(DATA_SOURCE_PREFIX) :]
    else:
        env = DEFAULT_ENV
    return env, str(task_id)


def _failed(message: str) -> dict[str, float | bool | str]:
    return {
        "score": 0.0,
        "gated": 0.0,
        "grounding": 0.0,
        "placement": 0.0,
        "collision": 0.0,
        "p_success": 0.0,
        "success": False,
        "format_ok": False,
        "error": message,
    }


async def compute_score(
    data_source: str,
    solution_str: str,
    ground_truth: Any,
    extra_info: Mapping[str, Any] | None = None,
    *,
    url: str | None = None,
    expert: str | None = None,
    expert_split: str | None = None,
    reward: str | None = None,
    timeout_s: float | None = None,
    max_batch_size: int = DEFAULT_MAX_BATCH_SIZE,
    linger_s: float = DEFAULT_LINGER_S,
    on_error: str = "raise",
    **kwargs: Any,
) -> dict[str, float | bool | str]:
    """Score one verl rollout with the service; concurrent calls on a loop share batched requests.

    The task id is `extra_info["task_id"]` (else `ground_truth`); the environment is `extra_info["env"]`,
    else `data_source` minus `vaora/`, else `phyre`. The keyword arguments come from
    `reward.custom_reward_function.reward_kwargs`; anything verl adds (e.g. `reward_router_address`)
    is ignored.

    Args:
        data_source: verl's data_source column, e.g. `vaora/phyre`.
        solution_str: The decoded response.
        ground_truth: `reward_model.ground_truth` (the task id, as `vaora-client dataset` writes it).
        extra_info: verl's extra_info column (`task_id`, `env`, ...).
        url: Service URL; `$VAORA_URL`, then http://127.0.0.1:8000.
        expert: `dqn`, `mc`, `hybrid`, `sim` or `none`; the service default when None.
        expert_split: Shipped learned expert (`full`, `cross1`-`cross3`: the split you train on).
        reward: Reward preset (`vaora`, `vaora-rg-rp`, `vaora-rg-rc`, `vaora-rg`, `eg`, `binary`); the
            service's default when None.
        timeout_s: Read timeout per batch request.
        max_batch_size: Items per HTTP request at most (the server's advertised limits may cut it).
        linger_s: How long a batch waits for more rollouts.
        on_error: What an outage does (no answer, 5xx or 429 after retrying for `$VAORA_RETRY_TOTAL_S`,
            600 s by default): `raise` (the default) raises `ServiceUnavailableError` and stops
            training; `zero` returns zeros with `error` set.

    Returns:
        `RESULT_KEYS` for every sample: the breakdown's numbers (`score` = gated + grounding) and
        `error` = "" — or, for a sample the service refused (an item error), zeros and the reason
        (counted in `ITEM_ERRORS`, the first of each code logged).

    Raises:
        ServiceUnavailableError: An outage, unless `on_error="zero"`.
        HTTPStatusError: The whole request was refused (4xx: a wrong setting such as an unknown expert).
        ValueError: No task id, or an unknown `on_error`.
    """
    del kwargs
    if on_error not in ON_ERROR:
        raise ValueError(f"on_error must be one of {ON_ERROR}, got {on_error!r}")
    env, task_id = task_of(data_source, extra_info, ground_truth)
    item = RewardItem(
        env=env,
        task_id=task_id,
        completion=solution_str,
        expert=expert,
        expert_split=expert_split,
        reward=reward,
    )
    coalescer = _coalescer(url_from_env(url), timeout_s, max_batch_size, linger_s)
    try:
        result = await coalescer.score(item)
    except VaoraError as exc:
        if not is_outage(exc):
            raise
        if on_error == "zero":
            return _failed(f"{type(exc).__name__}: {exc.message}")
        raise outage(exc, 1, "score such samples 0.0 with reward_kwargs.on_error: zero") from exc
    if isinstance(result, ItemError):
        ITEM_ERRORS.record(result)
        return _failed(f"ItemError[{result.code}]: {result.message}")
    return {
        "score": result.score,
        "gated": result.gated,
        "grounding": result.grounding,
        "placement": result.placement,
        "collision": result.collision,
        "p_success": result.p_success,
        "success": result.success,
        "format_ok": result.format_ok,
        "error": "",
    }
