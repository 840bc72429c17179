"""`POST /reward`: parse each completion's action, simulate it, ask the expert for p, score."""

from __future__ import annotations

from fastapi import APIRouter, Request

from service.deps import RuntimeDep, read_json, split_items
from service.openapi import request_body
from service.routes.common import ERROR_RESPONSES, entries, only, run_items
from service.schemas import RewardBatchOut, RewardItemIn, RewardOut
from service.work import RewardJob

router = APIRouter(tags=["reward"])


def _key(job: RewardJob) -> tuple[str, str]:
    return (job.env, job.task_id or "")


@router.post(
    "/reward",
    response_model=RewardOut | RewardBatchOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(RewardItemIn),
    summary="Score one completion or a batch: the VAORA reward breakdown",
)
async def reward(request: Request, runtime: RuntimeDep) -> RewardOut | RewardBatchOut:
    """`{env, task_id, completion, expert?, config?}` or `{outcome, completion}` -> breakdown.

    `{"items": [...]}` -> `{"results": [...]}` in order, a failed item as `{"error": ...}`.
    """
    settings = runtime.settings
    items = split_items(await read_json(request), RewardItemIn, settings)
    results = await run_items(runtime, items, lambda item: item.to_job(settings), _key)
    if items.batch:
        return RewardBatchOut.model_construct(results=entries(results))
    return RewardOut.model_construct(**only(results))
