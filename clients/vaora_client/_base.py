"""Everything a client does but I/O: URLs, request bodies, the retry policy, and decoding answers."""

from __future__ import annotations

import logging
import random
import uuid
from collections.abc import Callable, Mapping, Sequence
from typing import Any
from urllib.parse import quote

import httpx

from . import _batching, _decode
from ._batching import encode_json
from ._calls import Answer, Attempts, BatchPlan, Call, Op, Part, T, TimeoutArg
from ._config import (
    DEFAULT_MAX_BATCH_SIZE,
    DEFAULT_MAX_CONCURRENCY,
    DEFAULT_TIMEOUT,
    NO_RETRY,
    REQUEST_ID_HEADER,
    USE_CLIENT_DEFAULT,
    RetryPolicy,
    Timeout,
    api_key_from_env,
    url_from_env,
)
from ._failures import retry_reason, transport_error
from .errors import ItemError, RequestContext, TransportError
from .models import (
    DQNResult,
    Feedback,
    FeedbackItem,
    Outcome,
    OutcomeRewardItem,
    Prompt,
    Readiness,
    RemoteRewards,
    RewardBreakdown,
    RewardItem,
    ServerLimits,
    SimulateItem,
    TaskInfo,
)

MIN_ATTEMPT_S = 0.05  # an attempt needs at least this much of the budget left to be worth making
USER_AGENT = "vaora-client/0.1"  # sent on every request, so server logs can tell trainers apart
log = logging.getLogger("vaora_client")


class BaseClient:
    """Shared by `Client` and `AsyncClient`: all but sending, sleeping and closing.

    Args:
        url: Service base URL; `$VAORA_URL`, then http://127.0.0.1:8000 when None.
        timeout: Default per-attempt timeouts (a call may pass its own).
        retry: Retry policy for every call; None for the default outage policy, made now (so it reads
            `$VAORA_RETRY_TOTAL_S` as the environment is when the client is made).
        max_concurrency: Requests in flight at once; also the connection pool size.
        max_batch_size: Items per HTTP request at most; bigger batches are split and sent concurrently.
            Batches are also cut so that no request is over the server's advertised limits
            (`GET /limits`: `max_batch_items`, `max_body_bytes`).
        headers: Extra headers on every request.
        api_key: Bearer key sent on every request; None reads `$VAORA_API_KEY` (its first key).
        seed: Seed of the backoff jitter (tests); None draws from the OS.
    """

    def __init__(
        self,
        url: str | None = None,
        *,
        timeout: Timeout | None = DEFAULT_TIMEOUT,
        retry: RetryPolicy | None = None,
        max_concurrency: int = DEFAULT_MAX_CONCURRENCY,
        max_batch_size: int = DEFAULT_MAX_BATCH_SIZE,
        headers: Mapping[str, str] | None = None,
        api_key: str | None = None,
        seed: int | None = None,
    ) -> None:
        if max_concurrency < 1 or max_batch_size < 1:
            raise ValueError("max_concurrency and max_batch_size must be at least 1")
        self.base_url = httpx.URL(url_from_env(url).rstrip("/") + "/")
        self.timeout = timeout
        self.retry = RetryPolicy() if retry is None else retry
        self.server_limits: ServerLimits | None = None  # read from the server on the first batch
        self.max_concurrency = max_concurrency
        self.max_batch_size = max_batch_size
        self.headers = {"User-Agent": USER_AGENT, "Accept": "application/json", **dict(headers or {})}
        key = api_key_from_env(api_key)
        if key and not any(h.lower() == "authorization" for h in self.headers):
            self.headers["Authorization"] = f"Bearer {key}"
        self.reached = False  # set by the first answer of the service (any status): outages count from then
        self._random = random.Random(seed)

    def _limits(self) -> httpx.Limits:
        return httpx.Limits(
            max_connections=self.max_concurrency, max_keepalive_connections=self.max_concurrency
        )

    # -- requests -------------------------------------------------------------------------------

    @staticmethod
    def new_request_id() -> str:
        """A fresh request id (32 hex digits)."""
        return uuid.uuid4().hex

    def _url(self, path: str) -> httpx.URL:
        return self.base_url.join(path.lstrip("/"))

    def _build(self, http: httpx.Client | httpx.AsyncClient, call: Call, attempts: Attempts) -> httpx.Request:
        policy = call.retry or self.retry
        remaining = None if policy.total is None else policy.total - attempts.elapsed()
        timeout = self.timeout if call.timeout is USE_CLIENT_DEFAULT else call.timeout
        httpx_timeout = (timeout or Timeout(None, None, None, None)).to_httpx(remaining)
        headers = {REQUEST_ID_HEADER: call.request_id}
        if call.content is not None:
            headers["Content-Type"] = "application/json"
        return http.build_request(
            call.method,
            self._url(call.path),
            params=call.params,
            content=call.content,
            headers=headers,
            timeout=httpx_timeout,
        )

    def _context(self, call: Call, attempts: Attempts) -> RequestContext:
        return RequestContext(
            method=call.method,
            url=str(self._url(call.path)),
            request_id=call.request_id,
            attempts=attempts.count,
            elapsed=attempts.elapsed(),
        )

    # -- the retry policy -----------------------------------------------------------------------

    def _after(
        self,
        call: Call,
        attempts: Attempts,
        *,
        response: httpx.Response | None = None,
        error: httpx.TransportError | None = None,
    ) -> float | None:
        """After an attempt: seconds to wait before the next one, or None when `response` is final.

        Raises the wrapped transport error when `error` is not retried or no attempt is left.
        """
        policy = call.retry or self.retry
        hint = None
        if response is not None:
            self.reached = True
            if not policy.retries_status(response.status_code):
                return None
            hint = _decode.retry_after(response)
            if hint is not None and hint > policy.retry_after_max:
                return None
        elif not isinstance(error, httpx.TimeoutException | httpx.NetworkError | httpx.RemoteProtocolError):
            raise self._transport_error(call, attempts, error)
        delay = self._random.uniform(0.0, policy.backoff_cap(attempts.count))
        if hint is not None:
            delay = max(delay, hint)
        budget = policy.total
        never_answered = not self.reached and isinstance(error, httpx.ConnectError | httpx.ConnectTimeout)
        if never_answered and policy.first_contact is not None:
            budget = policy.first_contact if budget is None else min(budget, policy.first_contact)
        remaining = None if budget is None else budget - attempts.elapsed()
        # The budget is used to its end: the last wait is cut short so one more attempt lands at the
        # deadline, unless the server itself asked for a wait that runs past it.
        give_up = policy.out_of_attempts(attempts.count) or (
            remaining is not None and (remaining < MIN_ATTEMPT_S or (hint is not None and hint > remaining))
        )
        if give_up:
            if response is not None:
                return None
            raise self._transport_error(call, attempts, error)
        delay = delay if remaining is None else min(delay, remaining - MIN_ATTEMPT_S)
        log.warning(
            "%s %s: %s; retrying in %.1f s (attempt %d, %.0f s into a %s budget)",
            call.method, call.path, retry_reason(response, error), delay, attempts.count + 1, attempts.elapsed(),
            "no" if budget is None else f"{budget:.0f} s",
        )
        return delay

    def _transport_error(self, call: Call, attempts: Attempts, error: BaseException | None) -> TransportError:
        return transport_error(error, self._context(call, attempts), str(self.base_url), reached=self.reached)

    # -- answers --------------------------------------------------------------------------------

    @staticmethod
    def _ok(answer: Answer) -> httpx.Response:
        if not answer.response.is_success:
            raise _decode.status_error(answer.response, answer.context)
        return answer.response

    def _single_op(self, call: Call, decode: Callable[[Mapping[str, Any]], T]) -> Op[T]:
        def finish(answers: list[Answer]) -> T:
            (answer,) = answers
            body = _decode.payload(self._ok(answer), answer.context)
            return _decode.single(body, decode=decode, request_id=call.request_id, context=answer.context)

        return Op((call,), finish)

    # -- batches under the server's limits ----------------------------------------------------------

    def _limits_call(self, timeout: TimeoutArg) -> Call:
        return Call("GET", "/limits", self.new_request_id(), timeout)

    def _limits_from(self, answer: Answer) -> ServerLimits:
        """The server's advertised limits; the built-in defaults when it has no `/limits` (404)."""
        if answer.response.status_code == 404:
            limits = ServerLimits()
        else:
            limits = _decode.limits(_decode.payload(self._ok(answer), answer.context))
        self.server_limits = limits
        return limits

    def _plan(self, path: str, items: Sequence[Any], limits: ServerLimits, timeout: TimeoutArg) -> BatchPlan:
        """Cut `items` into requests of at most `max_batch_size` / `max_batch_items` items and
        `max_body_bytes` encoded bytes, in input order; an item over the byte limit alone is refused."""
        max_items = max(1, min(self.max_batch_size, limits.max_batch_items))
        encoded = [encode_json(item.to_json()) for item in items]
        groups, too_big = _batching.pack([len(b) for b in encoded], max_items, limits.max_body_bytes)
        refused = {
            index: ItemError(
                f"item is {len(encoded[index])} bytes as JSON; one request may be at most "
                f"{limits.max_body_bytes} bytes (the server's max_body_bytes)",
                index=index,
                code="payload_too_large",
            )
            for index in too_big
        }
        batch_id = self.new_request_id()
        parts = tuple(
            self._part(path, f"{batch_id}-{n}", tuple(g), encoded, timeout) for n, g in enumerate(groups)
        )
        return BatchPlan(len(items), parts, refused, encoded, path, timeout)

    @staticmethod
    def _part(
        path: str, request_id: str, indices: tuple[int, ...], encoded: Sequence[bytes], timeout: TimeoutArg
    ) -> Part:
        content = _batching.envelope(encoded, indices)
        return Part(indices, Call("POST", path, request_id, timeout, content=content))

    def _halves(self, plan: BatchPlan, part: Part) -> list[Part]:
        """A part the server refused as too large (413), cut in two; each half is sent on its own."""
        return [
            self._part(plan.path, f"{part.call.request_id}-{n}", indices, plan.encoded, plan.timeout)
            for n, indices in enumerate(_batching.halves(part.indices))
        ]

    def _part_results(
        self, part: Part, answer: Answer, decode: Callable[[Mapping[str, Any]], T]
    ) -> list[T | ItemError] | None:
        """One part's results in its items' order; None when the part must be cut in two and resent.

        A 413 means the server's limits are lower than this client knew: a part of several items is
        split (so no legal set of items fails for its size), a single item fails alone.
        """
        if answer.response.status_code == 413:
            if len(part.indices) > 1:
                return None
            error = _decode.status_error(answer.response, answer.context)
            return [
                ItemError(
                    error.message,
                    index=part.indices[0],
                    code=error.code or "payload_too_large",
                    field=error.field,
                    item_id=f"{part.call.request_id}:0",
                    context=answer.context,
                )
            ]
        body = _decode.payload(self._ok(answer), answer.context)
        out = _decode.results(
            body,
            expected=len(part.indices),
            decode=decode,
            first_index=0,
            request_id=part.call.request_id,
            context=answer.context,
        )
        for result in out:
            if isinstance(result, ItemError):
                result.index = part.indices[result.index]
        return out

    def _raw_op(self, call: Call, finish_one: Callable[[Answer], T]) -> Op[T]:
        return Op((call,), lambda answers: finish_one(answers[0]))

    # -- the operations, one per public method ----------------------------------------------------

    def _post(self, path: str, body: Any, timeout: TimeoutArg) -> Call:
        return Call("POST", path, self.new_request_id(), timeout, content=encode_json(body))

    def _op_simulate(self, item: SimulateItem, timeout: TimeoutArg) -> Op[Outcome]:
        return self._single_op(self._post("/simulate", item.to_json(), timeout), _decode.outcome)

    def _op_reward(self, item: RewardItem | OutcomeRewardItem, timeout: TimeoutArg) -> Op[RewardBreakdown]:
        return self._single_op(self._post("/reward", item.to_json(), timeout), _decode.breakdown)

    def _op_feedback(self, item: FeedbackItem, timeout: TimeoutArg) -> Op[Feedback]:
        return self._single_op(self._post("/feedback", item.to_json(), timeout), _decode.feedback)

    def _op_dqn(
        self,
        env: str,
        task_id: str,
        actions: Sequence[Sequence[float]],
        action_space: str,
        top_k: int | None,
        timeout: TimeoutArg,
    ) -> Op[DQNResult]:
        body: dict[str, Any] = {
            "env": env,
            "task_id": task_id,
            "actions": [list(map(float, a)) for a in actions],
            "action_space": action_space,
        }
        if top_k is not None:
            body["top_k"] = top_k
        return self._single_op(self._post("/dqn", body, timeout), _decode.dqn)

    def _op_splits(self, env: str, timeout: TimeoutArg) -> Op[list[str]]:
        call = Call("GET", "/tasks", self.new_request_id(), timeout, params={"env": env})
        return self._raw_op(call, lambda a: _decode.splits(_decode.payload(self._ok(a), a.context), a.context))

    def _op_tasks(self, env: str, split: str | None, timeout: TimeoutArg) -> Op[list[str]]:
        params = {"env": env, **({"split": split} if split else {})}
        call = Call("GET", "/tasks", self.new_request_id(), timeout, params=params)
        return self._raw_op(
            call, lambda a: _decode.task_ids(_decode.payload(self._ok(a), a.context), a.context)
        )

    def _op_task(self, env: str, task_id: str, timeout: TimeoutArg) -> Op[TaskInfo]:
        call = Call("GET", f"/tasks/{_quote(env)}/{_quote(task_id)}", self.new_request_id(), timeout)
        return self._single_op(call, lambda obj: _decode.task_info(obj, env=env, task_id=task_id))

    def _op_image(self, env: str, task_id: str, timeout: TimeoutArg) -> Op[bytes]:
        call = Call(
            "GET", f"/tasks/{_quote(env)}/{_quote(task_id)}/image.png", self.new_request_id(), timeout
        )
        return self._raw_op(call, lambda a: self._ok(a).content)

    def _op_prompt(self, env: str, task_id: str, timeout: TimeoutArg, tool: str | None = None) -> Op[Prompt]:
        params = {"tool": tool} if tool else None
        call = Call(
            "GET", f"/tasks/{_quote(env)}/{_quote(task_id)}/prompt", self.new_request_id(), timeout, params=params
        )
        return self._raw_op(
            call, lambda a: _decode.prompt(self._ok(a), env=env, task_id=task_id, context=a.context)
        )

    def _op_get_reward(
        self,
        query: Sequence[str],
        prompts: Sequence[str] | None,
        labels: Sequence[Any] | None,
        timeout: TimeoutArg,
    ) -> Op[RemoteRewards]:
        body = {"query": list(query), "prompts": list(prompts or []), "labels": list(labels or [])}
        call = self._post("/get_reward", body, timeout)
        return self._raw_op(
            call, lambda a: _decode.remote_rewards(_decode.payload(self._ok(a), a.context), a.context)
        )

    def _op_probe(self, path: str, timeout: TimeoutArg) -> Op[Readiness]:
        call = Call("GET", path, self.new_request_id(), timeout, retry=NO_RETRY)
        return self._raw_op(call, _decode.readiness)


def _quote(segment: str) -> str:
    """A path segment, percent-encoded (task ids such as `00000:001` stay readable)."""
    return quote(str(segment), safe=":@-._~")
