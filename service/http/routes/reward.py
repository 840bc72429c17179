"""`POST /reward`: parse each completion, simulate its action, ask the expert for p, score."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from service.http.deps import RuntimeDep, decoded
from service.http.openapi import request_body
from service.http.routes.common import ERROR_RESPONSES, answer, entries, only, run_items
from service.http.schemas import RewardBatchOut, RewardItemIn, RewardOut
from service.work import RewardJob

router = APIRouter(tags=["reward"])


def _key(job: RewardJob) -> tuple[str, str]:
    return (job.env, job.task_id or "")


@router.post(
    "/reward",
    response_model=RewardOut | RewardBatchOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(RewardItemIn, defaults=("expert", "expert_split", "reward")),
    summary="Score one completion or a batch: the VAORA reward breakdown",
)
async def reward(request: Request, runtime: RuntimeDep) -> Response:
    """`{env, task_id, completion, expert?, expert_split?, reward?, config?}` or `{outcome, completion}`.

    `{"items": [...], "expert"?, "expert_split"?, "reward"?}` -> `{"results": [...]}` in order, a failed
    item as `{"error": ...}`; the batch's `expert`, `expert_split` and `reward` apply to items without one.
    """
    body = await decoded(request, runtime, "reward")
    results = await run_items(runtime, body, _key)
    return await answer({"results": entries(results)} if body.batch else only(results))
