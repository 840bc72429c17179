"""The one place that reads the service's answers; API_ASSUMPTIONS.md lists the shapes it accepts."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import httpx

from .errors import (
    BadRequestError,
    DecodingError,
    HTTPStatusError,
    ItemError,
    NotFoundError,
    PayloadTooLargeError,
    RateLimitedError,
    RequestContext,
    ServerError,
)
from .models import (
    DQNResult,
    Feedback,
    Outcome,
    Prompt,
    RankedAction,
    Readiness,
    RemoteRewards,
    RewardBreakdown,
    ServerLimits,
    TaskInfo,
)

T = TypeVar("T")
BODY_EXCERPT_CHARS = 2000  # kept on HTTPStatusError.body; bounded so a 50 MB error page is not kept
LIST_KEYS = ("results", "items", "outputs")  # batch envelopes, first match wins
ID_LIST_KEYS = ("task_ids", "tasks", "ids", "results", "items")  # /tasks envelopes
BREAKDOWN_KEYS = ("breakdown", "reward", "result")  # a breakdown nested under one of these is unwrapped
# Keys that make an object a result, never a bare `{"code", "message"}` error object.
RESULT_MARKERS = frozenset({"gated", "score", "action_status", "p_success", "outcome", "objects", "task_ids"})
STATUS_ERRORS: dict[int, type[HTTPStatusError]] = {
    400: BadRequestError,
    404: NotFoundError,
    413: PayloadTooLargeError,
    422: BadRequestError,
    429: RateLimitedError,
}


def retry_after(response: httpx.Response) -> float | None:
    """`Retry-After` in seconds (delta-seconds form; HTTP dates are ignored), or None."""
    value = response.headers.get("Retry-After")
    if value is None:
        return None
    try:
        seconds = float(value.strip())
    except ValueError:
        return None
    return seconds if math.isfinite(seconds) and seconds >= 0 else None


def _error_fields(body: Any) -> tuple[str | None, str | None, str | None]:
    """(code, message, field) from `{"error": {...}}`, `{"error": "..."}`, or FastAPI's `{"detail": ...}`."""
    if not isinstance(body, Mapping):
        return None, None, None
    error = body.get("error")
    if isinstance(error, Mapping):
        return (
            _str(error.get("code") or error.get("type")),
            _str(error.get("message") or error.get("msg")),
            _field(error.get("field") or error.get("loc")),
        )
    if isinstance(error, str):
        return _str(body.get("code")), error, _field(body.get("field"))
    detail = body.get("detail")
    if isinstance(detail, str):
        return _str(body.get("code")), detail, _field(body.get("field"))
    if isinstance(detail, list) and detail and isinstance(detail[0], Mapping):
        first = detail[0]
        return _str(first.get("type")), _str(first.get("msg")), _field(first.get("loc"))
    if isinstance(detail, Mapping):
        return _error_fields({"error": detail})
    return None, None, None


def _str(value: Any) -> str | None:
    return None if value is None else str(value)


def _field(value: Any) -> str | None:
    if value is None:
        return None
    if isinstance(value, list | tuple):
        return ".".join(str(part) for part in value if part != "body") or None
    return str(value)


def status_error(response: httpx.Response, context: RequestContext) -> HTTPStatusError:
    """The typed error for a non-2xx answer."""
    text = response.text[:BODY_EXCERPT_CHARS]
    try:
        body = response.json()
    except ValueError:
        body = None
    code, message, field = _error_fields(body)
    message = message or f"HTTP {response.status_code} {response.reason_phrase}".strip()
    status = response.status_code
    cls = STATUS_ERRORS.get(status) or (ServerError if status >= 500 else HTTPStatusError)
    kwargs = dict(status_code=status, code=code, field=field, body=text, context=context)
    if cls is RateLimitedError:
        return RateLimitedError(message, retry_after=retry_after(response), **kwargs)
    return cls(message, **kwargs)


def payload(response: httpx.Response, context: RequestContext) -> Any:
    """The JSON body of a 2xx answer."""
    try:
        return response.json()
    except (ValueError, UnicodeDecodeError) as exc:
        raise DecodingError(f"answer is not JSON: {response.text[:200]!r}", context=context) from exc


def item_error(obj: Any, *, index: int, item_id: str, context: RequestContext) -> ItemError | None:
    """The item's error when `obj` is one, else None.

    An error is `{"error": {...} | "text"}`, or a bare `{"code", "message", ...}` with no result fields.
    """
    if not isinstance(obj, Mapping):
        return None
    if obj.get("error") in (None, "", {}):
        if not ("code" in obj and "message" in obj and not RESULT_MARKERS & obj.keys()):
            return None
        obj = {"error": obj}
    code, message, field = _error_fields(obj)
    return ItemError(
        message or "item failed", index=index, code=code, field=field, item_id=item_id, context=context
    )


def results(
    body: Any,
    *,
    expected: int,
    decode: Callable[[Mapping[str, Any]], T],
    first_index: int,
    request_id: str,
    context: RequestContext,
) -> list[T | ItemError]:
    """Decode a batch answer: `{"results": [...]}` (or a bare list), one entry per item, in order."""
    items = body
    if isinstance(body, Mapping):
        items = next((body[key] for key in LIST_KEYS if isinstance(body.get(key), list)), None)
    if not isinstance(items, list):
        raise DecodingError(f"batch answer has no results list: {str(body)[:200]}", context=context)
    if len(items) != expected:
        raise DecodingError(f"batch answer has {len(items)} results for {expected} items", context=context)
    out: list[T | ItemError] = []
    for offset, obj in enumerate(items):
        item_id = f"{request_id}:{offset}"
        error = item_error(obj, index=first_index + offset, item_id=item_id, context=context)
        out.append(error if error is not None else _decode_one(decode, obj, context))
    return out


def single(
    body: Any, *, decode: Callable[[Mapping[str, Any]], T], request_id: str, context: RequestContext
) -> T:
    """Decode a single-item answer (the object, or a one-element batch envelope); raise its ItemError."""
    obj = body
    if isinstance(body, Mapping):
        listed = next((body[key] for key in LIST_KEYS if isinstance(body.get(key), list)), None)
        if listed is not None and len(listed) == 1:
            obj = listed[0]
    error = item_error(obj, index=0, item_id=f"{request_id}:0", context=context)
    if error is not None:
        raise error
    return _decode_one(decode, obj, context)


def _decode_one(decode: Callable[[Mapping[str, Any]], T], obj: Any, context: RequestContext) -> T:
    if not isinstance(obj, Mapping):
        raise DecodingError(f"expected a JSON object, got {str(obj)[:200]}", context=context)
    try:
        return decode(obj)
    except (KeyError, TypeError, ValueError) as exc:
        raise DecodingError(f"unexpected answer {str(obj)[:200]}: {exc!r}", context=context) from exc


def _num(value: Any) -> float:
    if value is None or isinstance(value, bool) and not value:
        return 0.0
    number = float(value)
    return number if math.isfinite(number) else 0.0


def _flag(value: Any) -> bool:
    if isinstance(value, str):
        return value.strip().upper() in {"TRUE", "1", "SOLVED", "YES"}
    return bool(value)


def breakdown(obj: Mapping[str, Any]) -> RewardBreakdown:
    """A reward breakdown; tolerates nesting under `breakdown`/`reward`/`result` and missing fields."""
    for key in BREAKDOWN_KEYS:
        inner = obj.get(key)
        if isinstance(inner, Mapping) and ("gated" in inner or "score" in inner):
            obj = inner
            break
    if not any(key in obj for key in ("gated", "grounding", "score")):
        raise ValueError("no reward fields (gated, grounding, score)")
    gated, grounding = _num(obj.get("gated")), _num(obj.get("grounding"))
    score = _num(obj["score"]) if obj.get("score") is not None else gated + grounding
    version = obj.get("reward_version")
    return RewardBreakdown(
        gated=gated,
        grounding=grounding,
        placement=_num(obj.get("placement")),
        collision=_num(obj.get("collision")),
        p_success=_num(obj.get("p_success")),
        success=_flag(obj.get("success")),
        format_ok=_flag(obj.get("format_ok")),
        score=score,
        action=obj.get("action"),
        details=obj.get("details"),
        reward_version=None if version is None else str(version),
        raw=dict(obj),
    )


def feedback(obj: Mapping[str, Any]) -> Feedback:
    """A `/feedback` answer."""
    if not isinstance(obj.get("text"), str):
        raise ValueError("no feedback text")
    reward, episode = obj.get("reward"), obj.get("episode")
    status = obj.get("status")
    return Feedback(
        turn=int(obj.get("turn") or 0),
        text=obj["text"],
        status=None if status is None else str(status),
        frames=tuple(obj.get("frames") or ()),
        reward=breakdown(reward) if isinstance(reward, Mapping) else None,
        episode=dict(episode) if isinstance(episode, Mapping) else None,
        raw=dict(obj),
    )


def outcome(obj: Mapping[str, Any]) -> Outcome:
    """A simulation outcome; the status is `status` or `action_status`, nested `outcome` unwrapped."""
    if isinstance(obj.get("outcome"), Mapping):
        obj = obj["outcome"]
    status = obj.get("status", obj.get("action_status"))
    reason = obj.get("invalid_reason")
    return Outcome(
        status=None if status is None else str(status),
        invalid_reason=None if reason is None else str(reason),
        raw=dict(obj),
    )


def dqn(obj: Mapping[str, Any]) -> DQNResult:
    """A `/dqn` answer: `p_success` (or `p`, `probabilities`) list and an optional `top_k` list."""
    probs = next(
        (obj[key] for key in ("p_success", "p", "probabilities") if isinstance(obj.get(key), list)), None
    )
    if probs is None:
        raise ValueError("no p_success list")
    ranked = []
    for entry in obj.get("top_k") or ():
        if isinstance(entry, Mapping):
            ranked.append(RankedAction(tuple(float(v) for v in entry["action"]), float(entry["p_success"])))
        else:  # [[x, y, r], p]
            ranked.append(RankedAction(tuple(float(v) for v in entry[0]), float(entry[1])))
    return DQNResult(p_success=tuple(float(p) for p in probs), top_k=tuple(ranked))


def task_ids(body: Any, context: RequestContext) -> list[str]:
    """Task ids from a bare list or one under ID_LIST_KEYS (strings, or objects with `task_id`/`id`)."""
    items = body
    if isinstance(body, Mapping):
        items = next((body[key] for key in ID_LIST_KEYS if isinstance(body.get(key), list)), None)
    if not isinstance(items, list):
        raise DecodingError(f"no task id list in {str(body)[:200]}", context=context)
    ids = []
    for item in items:
        if isinstance(item, Mapping):
            item = item.get("task_id", item.get("id"))
        if item is None:
            raise DecodingError("a task entry has no id", context=context)
        ids.append(str(item))
    return ids


def splits(body: Any, context: RequestContext) -> list[str]:
    """The split names a `/tasks` answer lists under `splits`."""
    names = body.get("splits") if isinstance(body, Mapping) else None
    if not isinstance(names, list):
        raise DecodingError(f"no splits list in {str(body)[:200]}", context=context)
    return [str(name) for name in names]


def limits(body: Any) -> ServerLimits:
    """`GET /limits`: positive integers under the settings' names; a missing one keeps its default."""
    if not isinstance(body, Mapping):
        raise DecodingError(f"limits answer is not an object: {str(body)[:200]}")
    defaults = ServerLimits()
    values = {}
    for name in ("max_body_bytes", "max_batch_items"):
        value = body.get(name)
        values[name] = value if isinstance(value, int) and not isinstance(value, bool) and value > 0 else getattr(defaults, name)
    return ServerLimits(**values, advertised=True, raw=dict(body))


def task_info(obj: Mapping[str, Any], *, env: str, task_id: str) -> TaskInfo:
    """A task description; the whole object is kept in `raw`."""
    description = obj.get("description")
    return TaskInfo(
        env=str(obj.get("env", env)),
        task_id=str(obj.get("task_id", task_id)),
        description=None if description is None else str(description),
        raw=dict(obj),
        tools=tuple(
            str(t["name"] if isinstance(t, Mapping) else t) for t in obj.get("tools") or () if t is not None
        ),
    )


def prompt(response: httpx.Response, *, env: str, task_id: str, context: RequestContext) -> Prompt:
    """A prompt: JSON `{"prompt"|"text": ..., "image"|"image_url": ...}` or a text/plain body."""
    if "json" not in response.headers.get("content-type", ""):
        return Prompt(env=env, task_id=task_id, text=response.text)
    body = payload(response, context)
    if isinstance(body, str):
        return Prompt(env=env, task_id=task_id, text=body)
    if not isinstance(body, Mapping):
        raise DecodingError(f"unexpected prompt answer {str(body)[:200]}", context=context)
    text = next((body[key] for key in ("prompt", "text", "content") if isinstance(body.get(key), str)), None)
    if text is None:
        raise DecodingError(f"prompt answer has no prompt text: {json.dumps(body)[:200]}", context=context)
    image = next(
        (body[key] for key in ("image_url", "image", "image_path") if isinstance(body.get(key), str)), None
    )
    tool = body.get("tool")
    return Prompt(env=env, task_id=task_id, text=text, image_url=image, tool=tool if isinstance(tool, str) else None)


def remote_rewards(body: Any, context: RequestContext) -> RemoteRewards:
    """OpenRLHF's `{"rewards", "scores", "extra_logs"}`; `scores` defaults to `rewards`."""
    if not isinstance(body, Mapping) or not isinstance(body.get("rewards"), list):
        raise DecodingError(f"no rewards list in {str(body)[:200]}", context=context)
    rewards = tuple(_num(r) for r in body["rewards"])
    scores = tuple(_num(s) for s in body["scores"]) if isinstance(body.get("scores"), list) else rewards
    extra = body.get("extra_logs")
    return RemoteRewards(
        rewards=rewards, scores=scores, extra_logs=dict(extra) if isinstance(extra, Mapping) else {}
    )


def readiness(answer: Any) -> Readiness:
    """A probe answer: ok for any 2xx; the JSON body, if any, as detail."""
    response = answer.response
    try:
        body = response.json()
    except ValueError:
        body = {"text": response.text[:BODY_EXCERPT_CHARS]}
    return Readiness(
        ok=response.is_success,
        status_code=response.status_code,
        detail=body if isinstance(body, Mapping) else {"body": body},
    )
