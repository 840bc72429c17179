"""What every edge reader shares: the decoded request and the item envelope (the limits: `service.http.limits`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from service.errors import ItemError, item_error
from service.http.limits import Limits
from service.http.strict import batch_items, validate


@dataclass(frozen=True, slots=True)
class Decoded:
    """A request as jobs: one job or ItemError per item, in order; `image` for a GIF answer."""

    batch: bool
    entries: tuple[Any, ...]
    image: bool = False
    path: str = "items"  # where item i sits in the body: `items.i` (`labels.i` for /get_reward)


def items_of(body: Any, model: type, limits: Limits) -> tuple[bool, list[Any]] | ItemError:
    """(batch?, one validated model or ItemError per item); a request-level error as an ItemError."""
    if isinstance(body, dict) and "items" in body:
        raw = batch_items(body, model)
        if isinstance(raw, ItemError):
            return raw
        if len(raw) > limits.max_batch_items:
            return item_error(
                "limit_exceeded", "items",
                f"items: {len(raw)} given, limit {limits.max_batch_items} (VAORA_MAX_BATCH_ITEMS)",
            )
        return True, [validate(model, obj, ("items", i)) for i, obj in enumerate(raw)]
    if not isinstance(body, dict):
        return item_error("invalid", "body", 'body: must be a JSON object (one item or {"items": [...]})')
    item = validate(model, body)
    return item if isinstance(item, ItemError) else (False, [item])


def item_prefix(batch: bool, i: int) -> tuple[Any, ...]:
    return ("items", i) if batch else ()


def read_jobs(
    body: Any, limits: Limits, model: type, to_job: Callable[[Any, Limits, tuple[Any, ...]], Any]
) -> Decoded | ItemError:
    """One item or a batch of `model`; each valid item becomes `to_job(item, limits, its path)`."""
    read = items_of(body, model, limits)
    if isinstance(read, ItemError):
        return read
    batch, items = read
    return Decoded(batch, tuple(
        item if isinstance(item, ItemError) else to_job(item, limits, item_prefix(batch, i))
        for i, item in enumerate(items)
    ))

