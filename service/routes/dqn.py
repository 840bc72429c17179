"""`POST /dqn`: the expert's p_success for many actions on one task, optionally ranked."""

from __future__ import annotations

from fastapi import APIRouter, Request

from service.deps import RuntimeDep, read_json, run_jobs, split_items
from service.errors import ItemError, ServiceError, item_error
from service.openapi import request_body
from service.routes.common import ERROR_RESPONSES, only
from service.schemas import DqnIn, DqnOut

router = APIRouter(tags=["expert"])


@router.post(
    "/dqn",
    response_model=DqnOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(DqnIn, batch=False),
    summary="p_success per action from the expert (scene features computed once per call)",
)
async def dqn(request: Request, runtime: RuntimeDep) -> DqnOut:
    """`{env, task_id, actions: [[x, y, r], ...], action_space, top_k?}` -> `{p_success: [...], top_k?}`."""
    settings = runtime.settings
    body = await read_json(request)
    if isinstance(body, dict) and "items" in body:
        raise ServiceError(
            item_error(
                "invalid", "items", "items: /dqn takes one task per call; put the candidates in `actions`"
            )
        )
    item = split_items(body, DqnIn, settings).items[0]
    job = item.to_job(settings)  # type: ignore[union-attr]
    if isinstance(job, ItemError):
        raise ServiceError(job)
    return DqnOut.model_validate(only(await run_jobs(runtime, [job])))
