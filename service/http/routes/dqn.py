"""`POST /dqn`: the expert's p_success for many actions on one task, optionally ranked."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from service.http.deps import RuntimeDep, decoded, run_jobs
from service.http.openapi import request_body
from service.http.routes.common import ERROR_RESPONSES, answer, only
from service.http.schemas import DqnIn, DqnOut

router = APIRouter(tags=["expert"])


@router.post(
    "/dqn",
    response_model=DqnOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(DqnIn, batch=False),
    summary="p_success per action from the expert (scene features computed once per call)",
)
async def dqn(request: Request, runtime: RuntimeDep) -> Response:
    """`{env, task_id, actions: [[x, y, r], ...], action_space, top_k?, expert?, expert_split?}`.

    Answers `{p_success: [...], expert, expert_split, top_k?}`: which expert and split gave p.
    """
    body = await decoded(request, runtime, "dqn")
    return await answer(only(await run_jobs(runtime, list(body.entries))))
