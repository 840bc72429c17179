"""OpenAPI for bodies read by hand (validated item by item): request bodies and component schemas."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from service.http.schemas import (
    REF_TEMPLATE,
    DqnIn,
    ErrorEnvelope,
    GetRewardIn,
    OutcomeOut,
    RewardItemIn,
    RewardOut,
    SimulateItemIn,
)
from service.http.schemas.feedback import FeedbackItemIn


def request_body(
    model: type[BaseModel], batch: bool = True, defaults: tuple[str, ...] = ()
) -> dict[str, Any]:
    """`openapi_extra` documenting a body read by hand (one item, or `{"items": [...]}` when `batch`).

    `defaults`: item fields a batch may carry beside `items`, applied to its items.
    """
    ref = {"$ref": REF_TEMPLATE.format(model=model.__name__)}
    schema: dict[str, Any] = ref
    if batch:
        item_schema = model.model_json_schema(ref_template=REF_TEMPLATE)["properties"]
        schema = {
            "oneOf": [
                ref,
                {
                    "type": "object",
                    "required": ["items"],
                    "additionalProperties": False,
                    "properties": {
                        "items": {"type": "array", "items": ref},
                        **{name: item_schema[name] for name in defaults},
                    },
                },
            ]
        }
    extra = model.model_config.get("json_schema_extra") or {}
    examples = extra.get("examples") or []  # type: ignore[union-attr]
    content: dict[str, Any] = {"schema": schema}
    if examples:
        content["examples"] = {"one": {"value": examples[0]}}
        if batch:
            content["examples"]["batch"] = {"value": {"items": [examples[0], examples[0]]}}
    return {"requestBody": {"required": True, "content": {"application/json": content}}}


def component_schemas(models: tuple[type[BaseModel], ...]) -> dict[str, Any]:
    """JSON schemas of request models read by hand, for the OpenAPI `components` section."""
    out: dict[str, Any] = {}
    for model in models:
        schema = model.model_json_schema(ref_template=REF_TEMPLATE)
        out.update(schema.pop("$defs", {}))
        out[model.__name__] = schema
    return out


HAND_READ_MODELS: tuple[type[BaseModel], ...] = (
    SimulateItemIn,
    RewardItemIn,
    FeedbackItemIn,
    DqnIn,
    GetRewardIn,
    OutcomeOut,
    RewardOut,
    ErrorEnvelope,
)
