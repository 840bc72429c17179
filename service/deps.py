"""Request dependencies as `Annotated` aliases, and the body reader that validates items one by one."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Generic, TypeVar

from fastapi import Depends, Request
from pydantic import BaseModel, ValidationError
from starlette.requests import ClientDisconnect

from service.errors import ItemError, ServiceError, from_validation_errors, item_error
from service.metrics import Metrics
from service.pool import PoolClosedError, QueueFullError, WorkerPool
from service.settings import Settings

M = TypeVar("M", bound=BaseModel)


@dataclass(eq=False)
class Runtime:
    """What the lifespan builds: settings, the pool, the envs loaded in this process, metrics."""

    settings: Settings
    pool: WorkerPool
    metrics: Metrics
    envs: dict[str, Any]
    load_error: str | None = None


def get_runtime(request: Request) -> Runtime:
    """The app's Runtime (built in lifespan)."""
    return request.app.state.runtime


def get_app_settings(request: Request) -> Settings:
    """The app's Settings."""
    return request.app.state.runtime.settings


RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not valid JSON (use a finite number)")


async def read_json(request: Request) -> Any:
    """The parsed JSON body. NaN/Infinity are refused (400); the size limit is the middleware's.

    Raises:
        ServiceError: not JSON or not UTF-8.
    """
    try:
        raw = await request.body()
    except ClientDisconnect:
        raise ServiceError(
            item_error("invalid_json", "body", "the client went away before the body ended")
        ) from None
    try:
        return json.loads(raw, parse_constant=_reject_constant)
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise ServiceError(item_error("invalid_json", "body", f"body is not valid JSON: {exc}")) from None


@dataclass(frozen=True, slots=True)
class Items(Generic[M]):
    """A request's items, each validated or an ItemError; `batch` is True for `{"items": [...]}`."""

    batch: bool
    items: list[M | ItemError]


def split_items(body: Any, model: type[M], settings: Settings) -> Items[M]:
    """One item or `{"items": [...]}`: validate each item alone, so one bad item fails alone.

    Raises:
        ServiceError: the envelope itself is wrong, or the batch is over `max_batch_items`.
    """
    if isinstance(body, dict) and "items" in body:
        raw = body["items"]
        if not isinstance(raw, list):
            raise ServiceError(item_error("invalid", "items", "items: must be a list of objects"))
        if len(raw) > settings.max_batch_items:
            raise ServiceError(
                item_error(
                    "limit_exceeded",
                    "items",
                    f"items: {len(raw)} given, limit {settings.max_batch_items} (VAORA_MAX_BATCH_ITEMS)",
                )
            )
        return Items(True, [_validate(model, obj, ("items", i)) for i, obj in enumerate(raw)])
    if not isinstance(body, dict):
        raise ServiceError(
            item_error("invalid", "body", 'body: must be a JSON object (one item or {"items": [...]})')
        )
    item = _validate(model, body, ())
    if isinstance(item, ItemError):
        raise ServiceError(item)
    return Items(False, [item])


def _validate(model: type[M], obj: Any, prefix: tuple[Any, ...]) -> M | ItemError:
    try:
        return model.model_validate(obj)
    except ValidationError as exc:
        return from_validation_errors(exc.errors(include_url=False, include_context=False), prefix)


async def run_jobs(runtime: Runtime, jobs: Sequence[Any], keys: Sequence[Any] | None = None) -> list[Any]:
    """Run jobs on the pool and wait for all of them (results in order).

    Raises:
        ServiceError: 429 when the queue is full (with Retry-After), 503 while shutting down.
    """
    try:
        future = runtime.pool.submit(jobs, keys)
    except QueueFullError as exc:
        raise ServiceError(
            item_error("queue_full", "request", str(exc)), retry_after=exc.retry_after
        ) from None
    except PoolClosedError as exc:
        raise ServiceError(item_error("shutting_down", "request", str(exc)), retry_after=1) from None
    results = await asyncio.wrap_future(future)
    runtime.metrics.observe_results(jobs, results)
    return results
