"""`POST /simulate` (one item or a batch; `render: "gif"` for a picture) and `GET /simulate.gif`."""

from __future__ import annotations

import json

from fastapi import APIRouter, Query, Request, Response

from service.errors import ServiceError, item_error
from service.http.deps import RuntimeDep, decoded, run_jobs
from service.http.openapi import request_body
from service.http.routes.common import ERROR_RESPONSES, answer, entries, only, run_items, run_priced
from service.http.schemas import (
    MAX_ACTION_VALUES,
    MAX_MAGNITUDE,
    OutcomeOut,
    SimulateBatchOut,
    SimulateItemIn,
)
from service.work import RenderJob, SimulateJob

router = APIRouter(tags=["simulate"])


def _key(job: SimulateJob) -> tuple[str, str]:
    return (job.env, job.task_id)


@router.post(
    "/simulate",
    response_model=OutcomeOut | SimulateBatchOut,
    responses={200: {"content": {"image/gif": {}}, "description": "The outcome, or a GIF with render"},
               **ERROR_RESPONSES},
    openapi_extra=request_body(SimulateItemIn, defaults=("action_space",)),
    summary="Simulate one action or a batch: the outcome (status, events, placements, objects)",
)
async def simulate(request: Request, runtime: RuntimeDep) -> Response:
    """`{env, task_id, action, action_space}` -> outcome; `{"items": [...]}` -> `{"results": [...]}`.

    `"render": "gif"` on a single item answers the rollout as `image/gif`.
    """
    body = await decoded(request, runtime, "simulate")
    if body.image:
        return Response(only(await run_jobs(runtime, list(body.entries))), media_type="image/gif")
    results = await run_items(runtime, body, _key)
    return await answer({"results": entries(results)} if body.batch else only(results))


def _parse_action(text: str) -> tuple[float, ...]:
    """`0.5,0.5,0.5` or `[0.5, 0.5, 0.5]` -> numbers."""
    try:
        values = json.loads(text) if text.strip().startswith("[") else [float(v) for v in text.split(",")]
        if not isinstance(values, list) or not values or len(values) > MAX_ACTION_VALUES:
            raise ValueError
        if any(isinstance(v, bool) or not isinstance(v, (int, float, str)) for v in values):
            raise ValueError
        numbers = tuple(float(v) for v in values)
    except (ValueError, TypeError):
        raise ServiceError(
            item_error("bad_action", "action", "action: give numbers like 0.5,0.5,0.5 or [0.5,0.5,0.5]")
        ) from None
    if not all(abs(v) <= MAX_MAGNITUDE for v in numbers):
        raise ServiceError(item_error("bad_action", "action", f"action: numbers must be finite, at most "
                                      f"{MAX_MAGNITUDE:g} in size"))
    return numbers


@router.get(
    "/simulate.gif",
    response_class=Response,
    responses={200: {"content": {"image/gif": {}}}, **ERROR_RESPONSES},
    summary="The rollout of one action as an animated GIF (for a browser or curl)",
)
async def simulate_gif(
    runtime: RuntimeDep,
    task_id: str = Query(..., max_length=128, examples=["00000:000"]),
    action: str = Query(..., max_length=256, examples=["0.5,0.5,0.5"], description="x,y,r or [x,y,r]"),
    env: str = Query("phyre", max_length=64),
    action_space: str | None = Query(None, max_length=64, examples=["normalized"]),
    tool: str | None = Query(None, max_length=64),
) -> Response:
    """`GET /simulate.gif?env=phyre&task_id=00000:000&action=0.5,0.5,0.5`."""
    job = RenderJob(env, task_id, "gif", _parse_action(action), action_space, tool)
    return Response(only(await run_priced(runtime, [job])), media_type="image/gif")
