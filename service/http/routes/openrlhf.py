"""`POST /get_reward`: OpenRLHF's remote reward model shape over the same scoring as `/reward`."""

from __future__ import annotations

from fastapi import APIRouter, Request

from service.errors import ItemError
from service.http.deps import RuntimeDep, decoded
from service.http.openapi import request_body
from service.http.routes.common import ERROR_RESPONSES, run_items
from service.http.schemas import GetRewardIn, GetRewardOut

router = APIRouter(tags=["reward"])
LOGGED = ("gated", "grounding", "placement", "collision", "p_success", "success", "format_ok")


@router.post(
    "/get_reward",
    response_model=GetRewardOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(GetRewardIn, batch=False),
    summary="OpenRLHF remote reward model: {query, prompts, labels} -> {rewards, scores, extra_logs}",
)
async def get_reward(request: Request, runtime: RuntimeDep) -> GetRewardOut:
    """One reward per query; the task comes from `labels` (see GetRewardIn). A failed item scores 0."""
    results = await run_items(runtime, await decoded(request, runtime, "get_reward"))
    scores = [0.0 if isinstance(r, ItemError) else float(r.value["score"]) for r in results]
    logs = {
        key: [None if isinstance(r, ItemError) else float(r.value[key]) for r in results] for key in LOGGED
    }
    errors = [r.to_dict() if isinstance(r, ItemError) else None for r in results]
    return GetRewardOut.model_validate(
        {"rewards": scores, "scores": scores, "extra_logs": logs, "errors": errors}
    )
