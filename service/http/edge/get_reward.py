"""The edge of OpenRLHF's `POST /get_reward`: `{query, prompts, labels}`, one reward item per query."""

from __future__ import annotations

import json
from typing import Any

from service.errors import ItemError, item_error
from service.http.edge.reward import reward_job
from service.http.edge.types import Decoded, Limits
from service.http.schemas import GetRewardIn, RewardItemIn
from service.http.strict import validate


def read_get_reward(body: Any, limits: Limits) -> Decoded | ItemError:
    """OpenRLHF's `{query, prompts, labels}`: one reward item per query, errors at `labels.i`."""
    if not isinstance(body, dict):
        return item_error("invalid", "body", "body: must be a JSON object")
    request = validate(GetRewardIn, body)
    if isinstance(request, ItemError):
        return request
    n = len(request.query)
    for name, values in (("prompts", request.prompts), ("labels", request.labels)):
        if values is not None and len(values) != n:
            return item_error("invalid", name, f"{name}: {len(values)} given for {n} queries")
    if request.labels is None:
        return item_error("invalid", "labels", "labels: required, one task id per query")
    if n > limits.max_batch_items:
        return item_error("limit_exceeded", "query",
                          f"query: {n} given, limit {limits.max_batch_items} (VAORA_MAX_BATCH_ITEMS)")
    entries = []
    for i in range(n):
        prompt = None if request.prompts is None else request.prompts[i]
        query = request.query[i]
        completion = query[len(prompt):] if prompt and query.startswith(prompt) else query
        label = _label(request.labels[i], i)
        if isinstance(label, ItemError):
            entries.append(label)
            continue
        item = validate(RewardItemIn, {**label, "completion": completion}, ("labels", i))
        entries.append(item if isinstance(item, ItemError) else reward_job(item, limits, ("labels", i)))
    return Decoded(True, tuple(entries), path="labels")


def _label(label: Any, i: int) -> dict[str, Any] | ItemError:
    """A label as `{env, task_id, ...}`: a task id, `env/task_id`, or an object (or its JSON)."""
    if isinstance(label, str):
        text = label.strip()
        if not text.startswith("{"):
            env, sep, task = text.partition("/")
            return {"env": env, "task_id": task} if sep else {"task_id": text}
        try:
            label = json.loads(text)
        except RecursionError:  # json nests by recursion: 100k `{` would otherwise escape as a 500
            return item_error("invalid", f"labels.{i}", f"labels.{i}: JSON nested too deeply")
        except ValueError:
            return item_error("invalid", f"labels.{i}", f"labels.{i}: starts with '{{' but is not JSON")
    return label if isinstance(label, dict) else item_error("invalid", f"labels.{i}", f"labels.{i}: a string or "
                                                            f"an object")

