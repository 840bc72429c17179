"""Request dependencies as `Annotated` aliases, the body reader, and the hand-off to the pool."""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, Request
from starlette.requests import ClientDisconnect

from service.errors import ItemError, ServiceError, item_error
from service.http.decoder import Decoder
from service.http.edge.types import Decoded
from service.http.limits import Limits
from service.http.metrics import Metrics
from service.http.middleware import CLIENT_RECEIVE, ClientClosed
from service.pool.pool import WorkerPool
from service.pool.state import PoolClosedError, QueueFullError
from service.settings import Settings


@dataclass(eq=False)
class Runtime:
    """What the lifespan builds: settings and limits, the pool, the body decoder, envs, metrics."""

    settings: Settings
    limits: Limits
    pool: WorkerPool
    decoder: Decoder
    metrics: Metrics
    envs: dict[str, Any]
    load_error: str | None = None


def get_runtime(request: Request) -> Runtime:
    """The app's Runtime (built in lifespan)."""
    return request.app.state.runtime


RuntimeDep = Annotated[Runtime, Depends(get_runtime)]


async def read_body(request: Request) -> bytes:
    """The raw body (its size limit, time limit and media type are the edge middleware's).

    Raises:
        ServiceError: the client went away before the body ended.
    """
    try:
        return await request.body()
    except ClientDisconnect:
        raise ServiceError(
            item_error("invalid_json", "body", "the client went away before the body ended")
        ) from None


async def decoded(request: Request, runtime: Runtime, kind: str) -> Decoded:
    """The body as jobs (`service.http.edge`), decoded off the event loop when it is large.

    Raises:
        ServiceError: the body as a whole is wrong (not JSON, wrong envelope, over a limit).
    """
    result = await runtime.decoder.decode(kind, await read_body(request))
    if isinstance(result, ItemError):
        raise ServiceError(result)
    return result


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
    results = await _unless_client_leaves(runtime, future)
    runtime.metrics.observe_results(jobs, results)
    return results


async def _unless_client_leaves(runtime: Runtime, future: Any) -> list[Any]:
    """The batch's results, or ClientClosed once the client disconnects (its queued items dropped)."""
    waiter = asyncio.wrap_future(future)
    receive = CLIENT_RECEIVE.get()
    if receive is None:
        return await waiter
    gone = asyncio.ensure_future(_disconnected(receive))
    try:
        await asyncio.wait({waiter, gone}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        gone.cancel()
    if waiter.done() and not waiter.cancelled():
        return waiter.result()
    cancel = getattr(runtime.pool, "cancel", None)  # a backend without it lets the batch finish
    if cancel is not None:
        cancel(future)
    waiter.cancel()
    raise ClientClosed


async def _disconnected(receive: Any) -> None:
    """Returns when the client has gone (the body is already read: the next message is the disconnect)."""
    while (await receive())["type"] != "http.disconnect":
        pass


async def strict_query(request: Request) -> None:
    """Refuse query parameters the route does not declare (a typo is a 422, never silently ignored).

    Raises:
        ServiceError: an unknown parameter, named with the closest known one.
    """
    if not request.query_params:
        return
    from service.http.strict import unknown_error

    dependant = getattr(request.scope.get("route"), "dependant", None)
    known = tuple(_query_names(dependant)) if dependant is not None else ()
    for key in request.query_params:
        if key not in known:
            if not known:
                raise ServiceError(item_error("unknown_field", key[:64], f"{key[:64]}: unknown query "
                                              f"parameter; this route takes none"))
            raise ServiceError(unknown_error(key, known, ()))


def _query_names(dependant: Any) -> list[str]:
    names = [param.alias for param in dependant.query_params]
    for sub in dependant.dependencies:
        names.extend(_query_names(sub))
    return names
