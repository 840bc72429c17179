"""What the item routes share: run the valid items, put errors in their places, answer in order."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from service import logging as service_logging
from service.deps import Items, Runtime, run_jobs
from service.errors import ItemError, ServiceError
from service.schemas import ErrorEnvelope

ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorEnvelope, "description": text}
    for code, text in (
        (400, "Body is not JSON"),
        (404, "Unknown env or task"),
        (413, "Body, batch or action list over its limit"),
        (422, "A field has a wrong type or value; `error.field` names it"),
        (429, "Queue full; see Retry-After"),
        (503, "Not ready, shutting down, or a worker died on the item"),
        (504, "The item passed its deadline"),
    )
}


def error_entry(error: ItemError) -> dict[str, Any]:
    """A failed item in a batch answer."""
    return {"error": error.to_dict()}


async def run_items(
    runtime: Runtime,
    items: Items[Any],
    to_job: Callable[[Any], Any],
    key: Callable[[Any], Any] | None = None,
) -> list[Any]:
    """Run every valid item's job; return, per item in order, its `Done` or its ItemError."""
    out: list[Any] = [None] * len(items.items)
    jobs: list[Any] = []
    where: list[int] = []
    for i, item in enumerate(items.items):
        job = item if isinstance(item, ItemError) else to_job(item)
        if isinstance(job, ItemError):
            out[i] = job
        else:
            jobs.append(job)
            where.append(i)
    results = await run_jobs(runtime, jobs, None if key is None else [key(job) for job in jobs])
    for i, result in zip(where, results, strict=True):
        out[i] = result
    _log_failures(out, items.batch)
    return out


def _log_failures(results: Sequence[Any], batch: bool) -> None:
    """One log line per failed item, named `<request id>:<index>` as the client names it."""
    log = service_logging.get_logger()
    request_id = service_logging.REQUEST_ID.get()
    for i, result in enumerate(results):
        if isinstance(result, ItemError):
            log.info(
                "item failed",
                extra={
                    "fields": {
                        "item": f"{request_id}:{i}" if batch else request_id,
                        "code": result.code,
                        "field": result.field,
                    }
                },
            )


def entries(results: Sequence[Any]) -> list[dict[str, Any]]:
    """Batch answer entries: each value, or `{"error": ...}`."""
    return [error_entry(r) if isinstance(r, ItemError) else r.value for r in results]


def only(results: Sequence[Any]) -> Any:
    """The value of a one-item request, raising its error (the HTTP status comes from the code)."""
    (result,) = results
    if isinstance(result, ItemError):
        raise ServiceError(result)
    return result.value
