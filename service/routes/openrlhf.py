"""`POST /get_reward`: OpenRLHF's remote reward model shape over the same scoring as `/reward`."""

from __future__ import annotations

import json
from typing import Any

from fastapi import APIRouter, Request

from service.deps import Items, RuntimeDep, read_json, split_items
from service.errors import ItemError, ServiceError, from_validation_errors, item_error
from service.openapi import request_body
from service.routes.common import ERROR_RESPONSES, run_items
from service.schemas import GetRewardIn, GetRewardOut, RewardItemIn

router = APIRouter(tags=["reward"])
LOGGED = ("gated", "grounding", "placement", "collision", "p_success", "success", "format_ok")


def _label(label: Any) -> dict[str, Any]:
    """A label as `{env, task_id, ...}`: a task id, `env/task_id`, or an object (or its JSON)."""
    if isinstance(label, str):
        text = label.strip()
        if text.startswith("{"):
            try:
                label = json.loads(text)
            except ValueError:
                return {"task_id": text}
        else:
            env, sep, task = text.partition("/")
            return {"env": env, "task_id": task} if sep else {"task_id": text}
    return dict(label) if isinstance(label, dict) else {"task_id": label}


def _completion(query: str, prompt: str | None) -> str:
    return query[len(prompt) :] if prompt and query.startswith(prompt) else query


@router.post(
    "/get_reward",
    response_model=GetRewardOut,
    responses=ERROR_RESPONSES,
    openapi_extra=request_body(GetRewardIn, batch=False),
    summary="OpenRLHF remote reward model: {query, prompts, labels} -> {rewards, scores, extra_logs}",
)
async def get_reward(request: Request, runtime: RuntimeDep) -> GetRewardOut:
    """One reward per query; the task comes from `labels` (see GetRewardIn). A failed item scores 0."""
    settings = runtime.settings
    body = split_items(await read_json(request), GetRewardIn, settings).items[0]
    assert not isinstance(body, ItemError)
    n = len(body.query)
    for name, values in (("prompts", body.prompts), ("labels", body.labels)):
        if values is not None and len(values) != n:
            raise ServiceError(item_error("invalid", name, f"{name}: {len(values)} given for {n} queries"))
    if body.labels is None:
        raise ServiceError(item_error("invalid", "labels", "labels: required, one task id per query"))
    if n > settings.max_batch_items:
        raise ServiceError(
            item_error(
                "limit_exceeded",
                "query",
                f"query: {n} given, limit {settings.max_batch_items} (VAORA_MAX_BATCH_ITEMS)",
            )
        )
    items: list[RewardItemIn | ItemError] = []
    for i in range(n):
        raw = {
            **_label(body.labels[i]),
            "completion": _completion(body.query[i], None if body.prompts is None else body.prompts[i]),
        }
        try:
            items.append(RewardItemIn.model_validate(raw))
        except ValueError as exc:
            items.append(
                from_validation_errors(
                    getattr(exc, "errors", lambda **_: [])(include_url=False), ("labels", i)
                )
            )
    results = await run_items(runtime, Items(True, items), lambda item: item.to_job(settings))
    scores = [0.0 if isinstance(r, ItemError) else float(r.value["score"]) for r in results]
    logs = {
        key: [None if isinstance(r, ItemError) else float(r.value[key]) for r in results] for key in LOGGED
    }
    errors = [r.to_dict() if isinstance(r, ItemError) else None for r in results]
    return GetRewardOut.model_validate(
        {"rewards": scores, "scores": scores, "extra_logs": logs, "errors": errors}
    )
