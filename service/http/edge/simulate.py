"""The edge of `POST /simulate`: one item (a GIF when `render` is `gif`) or a batch of outcomes."""

from __future__ import annotations

from typing import Any

from service.errors import ItemError, item_error
from service.http.edge.types import Decoded, Limits, items_of
from service.http.schemas import SimulateItemIn
from service.http.strict import field_path
from service.work.jobs import RenderJob, SimulateJob


def read_simulate(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/simulate`: one item (a GIF when `render` is `gif`) or a batch of outcomes."""
    read = items_of(body, SimulateItemIn, limits)
    if isinstance(read, ItemError):
        return read
    batch, items = read
    if not batch and items[0].render == "gif":
        item = items[0]
        job = RenderJob(item.env, item.task_id, "gif", tuple(item.action), item.action_space, item.tool)
        return Decoded(False, (job,), image=True)
    entries = []
    for i, item in enumerate(items):
        if not isinstance(item, ItemError) and batch and item.render is not None:
            item = item_error("invalid", field_path(("items", i), "render"),
                              "render: a single item only (a batch answers outcomes)")
        entries.append(item if isinstance(item, ItemError) else SimulateJob(
            item.env, item.task_id, tuple(item.action), item.action_space, item.tool))
    return Decoded(batch, tuple(entries))

