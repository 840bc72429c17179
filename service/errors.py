"""Errors as values, and the one place that maps them to HTTP status codes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

# Error codes -> HTTP status. Every 4xx/5xx the service sends comes from this table.
STATUS_OF_CODE: dict[str, int] = {
    "invalid_json": 400,
    "invalid_host": 400,  # the Host header is not in VAORA_ALLOWED_HOSTS
    "invalid_http": 400,  # the request line or headers cannot be parsed
    "duplicate_header": 400,  # two Host or X-Request-ID headers: which one is meant is ambiguous
    "unauthorized": 401,  # VAORA_API_KEY is set and the bearer token is missing or wrong
    "body_timeout": 408,  # the body did not arrive in time (VAORA_BODY_TIMEOUT_S)
    "unsupported_media_type": 415,  # a POST body that is not application/json
    "header_too_large": 431,  # request line and headers past VAORA_MAX_HEADER_BYTES
    "invalid": 422,  # a field has the wrong type or value
    "unknown_field": 422,  # a field the endpoint does not know; the message names the closest one
    "unknown_env": 404,
    "unknown_task": 404,
    "unknown_split": 422,  # a query value, not a resource: the message lists the known splits
    "bad_action": 422,
    "bad_outcome": 422,
    "bad_config": 422,
    "expert_unsupported": 422,  # the expert does not cover that environment
    "limit_exceeded": 413,  # body bytes, batch items, /dqn actions
    "completion_too_long": 422,
    "not_found": 404,
    "method_not_allowed": 405,
    "queue_full": 429,
    "client_closed": 499,  # the client left before its answer (nginx's convention); its work was dropped
    "not_ready": 503,
    "expert_unavailable": 503,
    "worker_crashed": 503,
    "item_timeout": 504,
    "shutting_down": 503,
    # Stored episodes of the stateful protocols (service.sessions):
    "capacity_reached": 503,  # VAORA_MAX_SESSIONS episodes are open
    "unknown_episode": 404,  # never started, closed, or idle past VAORA_SESSION_IDLE_S
    "episode_exists": 409,  # a reset named the id of an open episode
    "episode_busy": 409,  # a step of the episode is still running
    "episode_done": 409,  # a step after the episode ended (solved or out of attempts)
    "no_episode": 409,  # a step or state before any reset on this connection
    "internal": 500,
}
# A worker fault is not the caller's: 503/504 tell a client to retry later.
RETRYABLE_CODES = frozenset({"queue_full", "not_ready", "worker_crashed", "item_timeout", "shutting_down",
                             "capacity_reached"})
MESSAGE_CHARS = 300  # messages echo caller input; cut it so a 50 MB string is not sent back


@dataclass(frozen=True, slots=True)
class ItemError:
    """Why one item failed: a code from `STATUS_OF_CODE`, the input field at fault, and a message."""

    code: str
    field: str
    message: str

    @property
    def status(self) -> int:
        """The HTTP status of this error."""
        return STATUS_OF_CODE.get(self.code, 500)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: `{"code", "field", "message", "status"}`."""
        return {"code": self.code, "field": self.field, "message": self.message, "status": self.status}

    def at(self, path: str) -> ItemError:
        """This error of an item found at `path` (`items.3`): its field as `items.3.task_id`.

        A field that already starts with `path` is left alone; the pool's own `request` becomes `path`.
        """
        if self.field == path or self.field.startswith(path + "."):
            return self
        field = path if self.field in ("request", "body", "") else f"{path}.{self.field}"
        return ItemError(self.code, field, self.message)


def item_error(code: str, field: str, message: str) -> ItemError:
    """An ItemError with its message cut to `MESSAGE_CHARS`."""
    if len(message) > MESSAGE_CHARS:
        message = message[: MESSAGE_CHARS - 3] + "..."
    return ItemError(code=code, field=field, message=message)


class ServiceError(Exception):
    """An ItemError raised through a handler: the app's exception handler answers it."""

    def __init__(self, error: ItemError, retry_after: int | None = None) -> None:
        super().__init__(error.message)
        self.error = error
        self.retry_after = retry_after


def sim_error_code(exc: Exception) -> str:
    """The code of a `sim.errors.SimError` (by its class)."""
    from sim.errors import BadActionError, UnknownEnvironmentError, UnknownSplitError, UnknownTaskError

    for cls, code in (
        (UnknownEnvironmentError, "unknown_env"),
        (UnknownTaskError, "unknown_task"),
        (UnknownSplitError, "unknown_split"),
        (BadActionError, "bad_action"),
    ):
        if isinstance(exc, cls):
            return code
    return "invalid"


def from_sim_error(exc: Exception) -> ItemError:
    """A `SimError` as an ItemError naming its field."""
    return item_error(sim_error_code(exc), getattr(exc, "field", "request"), str(exc))


def from_validation_errors(errors: list[dict[str, Any]], prefix: tuple[Any, ...] = ()) -> ItemError:
    """The first of pydantic's errors as an ItemError naming the field path (e.g. `items.3.action`)."""
    if not errors:
        return item_error("invalid", ".".join(map(str, prefix)) or "body", "invalid request")
    first = errors[0]
    loc = tuple(part for part in (*prefix, *first.get("loc", ())) if part != "body")
    field = ".".join(str(part) for part in loc) or "body"
    message = str(first.get("msg", "invalid value"))
    code = (
        "completion_too_long"
        if loc[-1:] == ("completion",) and first.get("type") == "string_too_long"
        else "invalid"
    )
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return item_error(code, field, f"{field}: {message}{more}")
