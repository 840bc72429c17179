"""`POST /feedback`: multi-turn — what the latest attempt did, its reward, and the episode's reward."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from service.http.deps import RuntimeDep, decoded
from service.http.openapi import request_body
from service.http.routes.common import ERROR_RESPONSES, answer, entries, only, run_items
from service.http.schemas.feedback import FeedbackBatchOut, FeedbackItemIn, FeedbackOut
from service.work.jobs import FeedbackJob

router = APIRouter(tags=["feedback"])


def _key(job: FeedbackJob) -> tuple[str, str]:
    return (job.env, job.task_id)


@router.post(
    "/feedback",
    response_model=FeedbackOut | FeedbackBatchOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(FeedbackItemIn, defaults=("expert", "expert_split", "reward")),
    summary="Multi-turn: the latest attempt's feedback (text, key frames), its reward and the episode's",
)
async def feedback(request: Request, runtime: RuntimeDep) -> Response:
    """`{env, task_id, attempts: [{completion} | {action, action_space?, tool?}, ...], expert?, reward?,
    discount?, frames?}` or `{"items": [...]}`. Stateless: send the whole episode each turn
    (docs/feedback.md)."""
    body = await decoded(request, runtime, "feedback")
    results = await run_items(runtime, body, _key)
    return await answer({"results": entries(results)} if body.batch else only(results))
