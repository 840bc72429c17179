"""What every edge reader shares: the limits it reads, the decoded request, the item envelope."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

from service.errors import ItemError, item_error
from service.http.schemas import (
    MAX_ACTION_VALUES,
    MAX_MAGNITUDE,
    MAX_OBJECTS_PER_NAME,
    MAX_OUTCOME_EVENTS,
    MAX_OUTCOME_OBJECTS,
)
from service.http.strict import batch_items, validate

# The MC and hybrid experts run K rollouts per action (~3 ms each): 4096 rollouts ~ 12 s of one core,
# inside the default 30 s item deadline.
MAX_MC_ROLLOUTS = 4096
# Every request is priced in rollouts (service.http.edge.cost): a GRPO step of 4,096 completions with the
# learned expert is 4,096; twice that is ~25 s of one core at ~3 ms per rollout.
MAX_ROLLOUTS_PER_REQUEST = 8192


@dataclass(frozen=True, slots=True)
class Limits:
    """What the edge needs of the settings; also the body of `GET /limits`."""

    max_body_bytes: int
    max_batch_items: int
    max_completion_chars: int
    max_dqn_actions: int
    queue_limit: int
    item_timeout_s: float
    chunk_items: int
    expert: str
    expert_split: str
    reward: str
    mc_k: int
    mc_sigma: float
    hybrid_k: int
    hybrid_prior: float
    max_rollouts_per_request: int = MAX_ROLLOUTS_PER_REQUEST
    max_mc_rollouts: int = MAX_MC_ROLLOUTS
    max_action_values: int = MAX_ACTION_VALUES
    max_outcome_objects: int = MAX_OUTCOME_OBJECTS
    max_objects_per_name: int = MAX_OBJECTS_PER_NAME
    max_outcome_events: int = MAX_OUTCOME_EVENTS
    max_magnitude: float = MAX_MAGNITUDE

    @classmethod
    def of(cls, settings: Any) -> Limits:
        """The limits of a `service.settings.Settings`."""
        names = [name for name in cls.__dataclass_fields__ if hasattr(settings, name)]
        return cls(**{name: getattr(settings, name) for name in names})

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, keys named as the settings."""
        return asdict(self)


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

