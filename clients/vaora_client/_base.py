"""Everything a client does but I/O: URLs, request bodies, the retry policy, and decoding answers."""

from __future__ import annotations

import random
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar
from urllib.parse import quote

import httpx

from . import _decode
from ._config import (
    DEFAULT_MAX_BATCH_SIZE,
    DEFAULT_MAX_CONCURRENCY,
    DEFAULT_RETRY,
    DEFAULT_TIMEOUT,
    NO_RETRY,
    REQUEST_ID_HEADER,
    USE_CLIENT_DEFAULT,
    RetryPolicy,
    Timeout,
    UseClientDefault,
    url_from_env,
)
from .errors import ConnectError, ItemError, RequestContext, TimeoutError, TransportError
from .models import (
    DQNResult,
    Outcome,
    OutcomeRewardItem,
    Prompt,
    Readiness,
    RemoteRewards,
    RewardBreakdown,
    RewardItem,
    SimulateItem,
    TaskInfo,
)

T = TypeVar("T")
TimeoutArg = Timeout | None | UseClientDefault
USER_AGENT = "vaora-client/0.1"  # sent on every request, so server logs can tell trainers apart


@dataclass(frozen=True, slots=True)
class Call:
    """One HTTP exchange to make, retried as a unit with the same request id."""

    method: str
    path: str
    request_id: str
    timeout: TimeoutArg = USE_CLIENT_DEFAULT
    retry: RetryPolicy | None = None
    params: Mapping[str, str] | None = None
    body: Any = None


@dataclass(frozen=True, slots=True)
class Answer:
    """The final response of a Call and the context it was got in."""

    response: httpx.Response
    context: RequestContext


@dataclass(frozen=True, slots=True)
class Op(Generic[T]):
    """What a public method does: its Calls (sent concurrently) and how their answers become the result."""

    calls: tuple[Call, ...]
    finish: Callable[[list[Answer]], T]


@dataclass(slots=True)
class Attempts:
    """Mutable bookkeeping of one Call's attempts."""

    started: float = field(default_factory=time.monotonic)
    count: int = 0

    def elapsed(self) -> float:
        """Seconds since the first attempt began."""
        return time.monotonic() - self.started


class BaseClient:
    """Shared by `Client` and `AsyncClient`: all but sending, sleeping and closing.

    Args:
        url: Service base URL; `$VAORA_URL`, then http://127.0.0.1:8000 when None.
        timeout: Default per-attempt timeouts (a call may pass its own).
        retry: Retry policy for every call.
        max_concurrency: Requests in flight at once; also the connection pool size.
        max_batch_size: Items per HTTP request; bigger batches are split and sent concurrently.
        headers: Extra headers on every request.
        seed: Seed of the backoff jitter (tests); None draws from the OS.
    """

    def __init__(
        self,
        url: str | None = None,
        *,
        timeout: Timeout | None = DEFAULT_TIMEOUT,
        retry: RetryPolicy = DEFAULT_RETRY,
        max_concurrency: int = DEFAULT_MAX_CONCURRENCY,
        max_batch_size: int = DEFAULT_MAX_BATCH_SIZE,
        headers: Mapping[str, str] | None = None,
        seed: int | None = None,
    ) -> None:
        if max_concurrency < 1 or max_batch_size < 1:
            raise ValueError("max_concurrency and max_batch_size must be at least 1")
        self.base_url = httpx.URL(url_from_env(url).rstrip("/") + "/")
        self.timeout = timeout
        self.retry = retry
        self.max_concurrency = max_concurrency
        self.max_batch_size = max_batch_size
        self.headers = {"User-Agent": USER_AGENT, "Accept": "application/json", **dict(headers or {})}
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
        return http.build_request(
            call.method,
            self._url(call.path),
            params=call.params,
            json=call.body,
            headers={REQUEST_ID_HEADER: call.request_id},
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
        out_of_budget = policy.total is not None and attempts.elapsed() + delay >= policy.total
        if attempts.count >= policy.max_attempts or out_of_budget:
            if response is not None:
                return None
            raise self._transport_error(call, attempts, error)
        return delay

    def _transport_error(self, call: Call, attempts: Attempts, error: BaseException | None) -> TransportError:
        context = self._context(call, attempts)
        if isinstance(error, httpx.TimeoutException):
            exc: TransportError = TimeoutError(f"timed out: {error!r}", context=context)
        elif isinstance(error, httpx.NetworkError | httpx.RemoteProtocolError):
            exc = ConnectError(f"connection failed: {error!r}", context=context)
        else:
            exc = TransportError(f"transport failed: {error!r}", context=context)
        exc.__cause__ = error
        return exc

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

    def _batch_op(
        self,
        path: str,
        items: Sequence[Any],
        decode: Callable[[Mapping[str, Any]], T],
        timeout: TimeoutArg,
    ) -> Op[list[T | ItemError]]:
        batch_id = self.new_request_id()
        starts = range(0, len(items), self.max_batch_size)
        calls = tuple(
            Call(
                "POST",
                path,
                f"{batch_id}-{n}",
                timeout,
                body={"items": [item.to_json() for item in items[start : start + self.max_batch_size]]},
            )
            for n, start in enumerate(starts)
        )

        def finish(answers: list[Answer]) -> list[T | ItemError]:
            out: list[T | ItemError] = []
            for call, start, answer in zip(calls, starts, answers, strict=True):
                body = _decode.payload(self._ok(answer), answer.context)
                out.extend(
                    _decode.results(
                        body,
                        expected=len(call.body["items"]),
                        decode=decode,
                        first_index=start,
                        request_id=call.request_id,
                        context=answer.context,
                    )
                )
            return out

        return Op(calls, finish)

    def _raw_op(self, call: Call, finish_one: Callable[[Answer], T]) -> Op[T]:
        return Op((call,), lambda answers: finish_one(answers[0]))

    # -- the operations, one per public method ----------------------------------------------------

    def _op_simulate(self, item: SimulateItem, timeout: TimeoutArg) -> Op[Outcome]:
        return self._single_op(
            Call("POST", "/simulate", self.new_request_id(), timeout, body=item.to_json()), _decode.outcome
        )

    def _op_simulate_batch(
        self, items: Sequence[SimulateItem], timeout: TimeoutArg
    ) -> Op[list[Outcome | ItemError]]:
        return self._batch_op("/simulate", items, _decode.outcome, timeout)

    def _op_reward(self, item: RewardItem | OutcomeRewardItem, timeout: TimeoutArg) -> Op[RewardBreakdown]:
        return self._single_op(
            Call("POST", "/reward", self.new_request_id(), timeout, body=item.to_json()), _decode.breakdown
        )

    def _op_reward_batch(
        self,
        items: Sequence[RewardItem | OutcomeRewardItem],
        timeout: TimeoutArg,
    ) -> Op[list[RewardBreakdown | ItemError]]:
        return self._batch_op("/reward", items, _decode.breakdown, timeout)

    def _op_dqn(
        self,
        env: str,
        task_id: str,
        actions: Sequence[Sequence[float]],
        action_space: str | None,
        top_k: int | None,
        timeout: TimeoutArg,
    ) -> Op[DQNResult]:
        body = {"env": env, "task_id": task_id, "actions": [list(map(float, a)) for a in actions]}
        body.update({k: v for k, v in (("action_space", action_space), ("top_k", top_k)) if v is not None})
        return self._single_op(Call("POST", "/dqn", self.new_request_id(), timeout, body=body), _decode.dqn)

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

    def _op_prompt(self, env: str, task_id: str, timeout: TimeoutArg) -> Op[Prompt]:
        call = Call("GET", f"/tasks/{_quote(env)}/{_quote(task_id)}/prompt", self.new_request_id(), timeout)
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
        call = Call("POST", "/get_reward", self.new_request_id(), timeout, body=body)
        return self._raw_op(
            call, lambda a: _decode.remote_rewards(_decode.payload(self._ok(a), a.context), a.context)
        )

    def _op_probe(self, path: str, timeout: TimeoutArg) -> Op[Readiness]:
        call = Call("GET", path, self.new_request_id(), timeout, retry=NO_RETRY)
        return self._raw_op(call, _decode.readiness)


def _quote(segment: str) -> str:
    """A path segment, percent-encoded (task ids such as `00000:001` stay readable)."""
    return quote(str(segment), safe=":@-._~")
