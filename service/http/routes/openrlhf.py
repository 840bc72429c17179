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
    values = [None if isinstance(r, ItemError) else r.data for r in results]
    scores = [0.0 if v is None else float(v["score"]) for v in values]
    logs = {key: [None if v is None else float(v[key]) for v in values] for key in LOGGED}
    errors = [r.to_dict() if isinstance(r, ItemError) else None for r in results]
    return GetRewardOut.model_validate(
        {"rewards": scores, "scores": scores, "extra_logs": logs, "errors": errors}
    )
