"""What the item routes share: run the valid items, put errors in their places, answer in order."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import orjson
from fastapi.responses import JSONResponse, Response
from pydantic_core import to_jsonable_python

from service import logging as service_logging
from service.errors import ItemError, ServiceError
from service.http.deps import Runtime, run_jobs
from service.http.edge.cost import over_budget, same_work
from service.http.edge.types import Decoded
from service.http.schemas import ErrorEnvelope
from service.work import Encoded
from service.work.jobs import JSON_OPTIONS

ENCODE_SLICE_ITEMS = 256  # results per to_json call of a large answer (see `answer`)
ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorEnvelope, "description": text}
    for code, text in (
        (400, "Body is not JSON, or a Host not allowed"),
        (401, "VAORA_API_KEY is set and the bearer token is missing or wrong"),
        (404, "Unknown env or task"),
        (408, "The body did not arrive in time"),
        (413, "Body, batch or action list over its limit"),
        (415, "The body is not application/json"),
        (422, "A field has a wrong type or value; `error.field` names it"),
        (429, "Queue full; see Retry-After"),
        (503, "Not ready, shutting down, or a worker died on the item"),
        (504, "The item passed its deadline"),
    )
}


async def run_priced(runtime: Runtime, jobs: list[Any]) -> list[Any]:
    """Run jobs a route built itself (a GET's picture) under the same rollout budget as a decoded body.

    Raises:
        ServiceError: 413 past `VAORA_MAX_ROLLOUTS_PER_REQUEST`, else as `run_jobs`.
    """
    refusal = over_budget(jobs, runtime.limits, "request")
    if refusal is not None:
        raise ServiceError(refusal)
    return await run_jobs(runtime, jobs)


def error_entry(error: ItemError) -> dict[str, Any]:
    """A failed item in a batch answer."""
    return {"error": error.to_dict()}


async def run_items(runtime: Runtime, request: Decoded, key: Callable[[Any], Any] | None = None) -> list[Any]:
    """Run every item's job; return, per item in order, its `Done` or its ItemError (at its item path).

    The per-item bookkeeping of a large batch (hashing 4,096 jobs to share identical ones, placing and
    logging the results) runs in a thread: it is Python code, so the interpreter lets the event loop in
    every few milliseconds instead of after all of it.
    """
    large = len(request.entries) > ENCODE_SLICE_ITEMS
    plan = await _off_loop(large, _plan, request.entries, key)
    results = await run_jobs(runtime, plan.jobs, plan.keys)
    return await _off_loop(large, _place, request, plan, results)


async def _off_loop(large: bool, fn: Callable[..., Any], *args: Any) -> Any:
    return await asyncio.to_thread(fn, *args) if large else fn(*args)


@dataclass(frozen=True, slots=True)
class _Plan:
    """Which entries run (`where`), the distinct jobs they share, and each entry's run."""

    where: list[int]
    jobs: list[Any]
    runs: list[int]
    keys: list[Any] | None


def _plan(entries: Sequence[Any], key: Callable[[Any], Any] | None) -> _Plan:
    where = [i for i, entry in enumerate(entries) if not isinstance(entry, ItemError)]
    unique: dict[Any, int] = {}  # identical items share one run, answered in each item's place
    jobs: list[Any] = []
    runs: list[int] = []
    for i in where:
        n = unique.setdefault(same_work(entries[i]), len(jobs))
        if n == len(jobs):
            jobs.append(entries[i])
        runs.append(n)
    return _Plan(where, jobs, runs, None if key is None else [key(job) for job in jobs])


def _place(request: Decoded, plan: _Plan, results: Sequence[Any]) -> list[Any]:
    out: list[Any] = list(request.entries)
    for i, n in zip(plan.where, plan.runs, strict=True):
        out[i] = results[n]
    if request.batch:
        out = [r.at(f"{request.path}.{i}") if isinstance(r, ItemError) else r for i, r in enumerate(out)]
    _log_failures(out, request.batch)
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


class FastJSONResponse(JSONResponse):
    """JSON rendered by orjson (~10x faster than `json.dumps` on large answers); a worker's `Encoded`
    values go in as the bytes they are, anything orjson does not know (models, dataclasses) as pydantic
    renders it."""

    def render(self, content: Any) -> bytes:
        """The body bytes."""
        return to_json(content)


def to_json(content: Any) -> bytes:
    """`content` as JSON bytes: orjson, `Encoded` values embedded as they are (`orjson.Fragment`)."""
    return orjson.dumps(content, default=_jsonable, option=JSON_OPTIONS | orjson.OPT_PASSTHROUGH_DATACLASS)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Encoded):
        return orjson.Fragment(obj.raw)
    return to_jsonable_python(obj)


async def answer(content: Any) -> Response:
    """An item route's answer, sent as is: the values come from our own workers, so re-validating
    4,096 breakdowns against the response model (~0.1 s of event loop) buys nothing; the models still
    document the answer in OpenAPI.

    A large batch is encoded in a thread, `ENCODE_SLICE_ITEMS` results per `to_json` call: each call holds
    the GIL for its whole run, so the slices bound what the event loop waits for to one slice (the
    workers' results arrive encoded, so a slice is mostly copying bytes).
    """
    results = content.get("results") if isinstance(content, dict) else None
    if not isinstance(results, list) or len(results) <= ENCODE_SLICE_ITEMS:
        return FastJSONResponse(content)
    return Response(await asyncio.to_thread(_encode_results, results), media_type="application/json")


def _encode_results(results: list[Any]) -> bytes:
    """`{"results": [...]}` as `to_json` writes it, one slice of results at a time."""
    slices = (to_json(results[i : i + ENCODE_SLICE_ITEMS])[1:-1]
              for i in range(0, len(results), ENCODE_SLICE_ITEMS))
    return b'{"results":[' + b",".join(slices) + b"]}"


def entries(results: Sequence[Any]) -> list[dict[str, Any]]:
    """Batch answer entries: each value, or `{"error": ...}`."""
    return [error_entry(r) if isinstance(r, ItemError) else r.value for r in results]


def only(results: Sequence[Any]) -> Any:
    """The value of a one-item request, raising its error (the HTTP status comes from the code)."""
    (result,) = results
    if isinstance(result, ItemError):
        raise ServiceError(result)
    return result.value
