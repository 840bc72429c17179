"""The edge middleware: every decision about a request made before its handler runs, and its refusals.

Request id, one Host and X-Request-ID (400), Host allow-list (400), bearer auth (401), JSON-only POST
bodies (415), body size (413) and time (408) limits, a JSON 500 for a genuine bug on a connection that
stays usable, access log, metrics.
"""

from __future__ import annotations

import asyncio
import hmac
import re
import time
import uuid
from contextvars import ContextVar
from typing import Any

from fastapi.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service import logging as service_logging
from service.errors import ItemError, item_error
from service.http.metrics import Metrics
from service.settings import Settings

REQUEST_ID_HEADER = "x-request-id"
SINGLE_HEADERS = (b"host", REQUEST_ID_HEADER.encode())  # at most one of each per request
REQUEST_ID_OK = re.compile(r"^[A-Za-z0-9._:\-]{1,128}$")  # echoed in headers and logs: no spaces or controls
DRAIN_FACTOR = 8  # an over-limit body up to 8x the limit is read and dropped so the client sees the 413
DRAIN_TIMEOUT_S = 5.0  # a refused body is read and dropped for at most this long
# The request's own `receive`, so a handler waiting on workers can tell when its client has left.
CLIENT_RECEIVE: ContextVar[Receive | None] = ContextVar("vaora_client_receive", default=None)


class ClientClosed(Exception):
    """The client disconnected before its answer: its queued work was dropped (logged as 499)."""


class _TooLarge(Exception):
    pass


class _BodyTimeout(Exception):
    pass


JSON_TYPES = ("application/json",)  # and any `application/<x>+json`
DOCS_ASSETS = "/docs-assets"
# Open even with VAORA_API_KEY: health, the limits, the API's documentation and the viewer page (its
# code and constants: they hold no data; the page sends the key on every API call it makes).
OPEN_PATHS = ("/healthz", "/readyz", "/limits", "/docs", "/redoc", "/openapi.json", DOCS_ASSETS, "/viewer")


def _media_type(headers: dict[bytes, bytes]) -> str:
    return headers.get(b"content-type", b"").decode("latin-1").split(";")[0].strip().lower()


def _is_json(media_type: str) -> bool:
    return media_type in JSON_TYPES or (media_type.startswith("application/") and media_type.endswith("+json"))


def host_name(headers: dict[bytes, bytes]) -> str:
    """The request's Host, lower-cased, without its port (an IPv6 literal without its brackets)."""
    host = headers.get(b"host", b"").decode("latin-1").strip().lower()
    if host.startswith("["):  # [::1]:8000
        return host[1 : host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def bearer_ok(headers: dict[bytes, bytes], keys: tuple[bytes, ...]) -> bool:
    """Constant-time check of `Authorization: Bearer <key>` against every key (no early exit)."""
    scheme, _, token = headers.get(b"authorization", b"").partition(b" ")
    token = token.strip() if scheme.lower() == b"bearer" else b""
    return any([hmac.compare_digest(token, key) for key in keys]) and bool(token)


def _auth_refusal(headers: dict[bytes, bytes]) -> ItemError:
    """401 that tells a missing key from a wrong one (the key itself is never echoed)."""
    if not headers.get(b"authorization", b"").strip():
        return item_error("unauthorized", "authorization", "authorization: key missing: this server needs "
                          "'Authorization: Bearer <key>' (the client reads VAORA_API_KEY)")
    return item_error("unauthorized", "authorization", "authorization: key wrong: the bearer key sent is not "
                      "one of the server's VAORA_API_KEY keys (or the header is not 'Bearer <key>')")


class EdgeMiddleware:
    """Everything decided about a request before a handler runs, and what it answers when it fails.

    Request id (from `X-Request-ID` or made), Host allow-list (400), bearer auth (401), JSON-only POST
    bodies (415), body size (413) and time (408) limits, a JSON 500 for a genuine bug (the connection
    stays usable), access log and metrics.
    """

    def __init__(self, app: ASGIApp, settings: Settings, metrics: Metrics) -> None:
        self.app = app
        self.limit = settings.max_body_bytes
        self.body_timeout_s = settings.body_timeout_s
        self.hosts = settings.host_allow_list()
        self.keys = tuple(key.encode() for key in settings.api_keys())
        self.metrics = metrics
        self.log = service_logging.get_logger()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Wrap one HTTP request."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        raw_headers = scope.get("headers") or ()
        headers = dict(raw_headers)
        given = headers.get(REQUEST_ID_HEADER.encode(), b"").decode("latin-1")
        request_id = given if REQUEST_ID_OK.match(given) else uuid.uuid4().hex
        token = service_logging.REQUEST_ID.set(request_id)
        receive_token = CLIENT_RECEIVE.set(receive)
        status = {"code": 500, "started": False}

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                status["code"], status["started"] = message["status"], True
                message["headers"] = [
                    *message.get("headers", []),
                    (REQUEST_ID_HEADER.encode(), request_id.encode()),
                ]
            await send(message)

        seen = 0
        deadline = time.monotonic() + self.body_timeout_s

        async def guarded_receive() -> Message:
            nonlocal seen
            try:
                message = await asyncio.wait_for(receive(), max(0.0, deadline - time.monotonic()))
            except TimeoutError:
                raise _BodyTimeout from None
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise _TooLarge
            return message

        try:
            declared = int(headers.get(b"content-length", b"0") or 0)
        except ValueError:
            declared = 0
        try:
            refusal = _duplicate(raw_headers) or self._refusal(scope, headers)
            if refusal is not None:
                await self._drain(receive, 0, declared)
                await self._answer(send_with_id, refusal, close=declared > self.limit)
            elif declared > self.limit:
                await self._drain(receive, 0, declared)
                await self._too_large(send_with_id, declared)
            else:
                await self.app(scope, guarded_receive, send_with_id)
        except _TooLarge:
            if not status["started"]:
                await self._drain(receive, seen, declared)
                await self._too_large(send_with_id, seen)
        except ClientClosed:  # nobody reads this answer; it makes the access log and metrics say 499
            if not status["started"]:
                await self._answer(send_with_id, item_error("client_closed", "request", "request: the "
                                   "client disconnected; its queued items were dropped"), close=True)
        except _BodyTimeout:
            if not status["started"]:
                error = item_error("body_timeout", "body", f"body: not received within {self.body_timeout_s:g} s "
                                   f"(VAORA_BODY_TIMEOUT_S)")
                await self._answer(send_with_id, error, close=True)
        except Exception:  # a genuine bug: logged, answered as JSON, the connection stays usable
            self.log.exception("unhandled error")
            if not status["started"]:
                await self._answer(send_with_id, item_error("internal", "request", "internal error (logged "
                                   f"with request id {request_id})"), close=False)
        finally:
            seconds = time.perf_counter() - started
            route = scope.get("route")
            path = getattr(route, "path", None) or "unmatched"
            self.metrics.observe_request(path, scope.get("method", ""), int(status["code"]), seconds)
            self.log.info(
                "request",
                extra={
                    "fields": {
                        "method": scope.get("method"),
                        "path": scope.get("path"),
                        "status": status["code"],
                        "ms": round(seconds * 1000, 2),
                    }
                },
            )
            service_logging.REQUEST_ID.reset(token)
            CLIENT_RECEIVE.reset(receive_token)

    def _refusal(self, scope: Scope, headers: dict[bytes, bytes]) -> ItemError | None:
        """Why the request is refused before its handler runs (host, auth, media type), or None."""
        if self.hosts is not None and host_name(headers) not in self.hosts:
            return item_error("invalid_host", "host", f"host: {host_name(headers)[:64]!r} is not served "
                              f"(VAORA_ALLOWED_HOSTS: {', '.join(self.hosts)})")
        path = scope.get("path", "")
        if self.keys and not any(path == p or path.startswith(p + "/") for p in OPEN_PATHS):
            if not bearer_ok(headers, self.keys):
                return _auth_refusal(headers)
        if scope.get("method") == "POST" and not _is_json(_media_type(headers)):
            given = _media_type(headers) or "none"
            return item_error("unsupported_media_type", "content-type",
                              f"content-type: {given[:64]!r}; POST bodies must be application/json")
        return None

    async def _drain(self, receive: Receive, seen: int, declared: int) -> None:
        """Read and drop the rest of a refused body (up to DRAIN_FACTOR x the limit, within the deadline)."""
        more = True
        deadline = time.monotonic() + min(self.body_timeout_s, DRAIN_TIMEOUT_S)
        while more and seen <= DRAIN_FACTOR * self.limit:
            try:
                message = await asyncio.wait_for(receive(), max(0.0, deadline - time.monotonic()))
            except TimeoutError:
                return
            if message["type"] != "http.request":
                return
            seen += len(message.get("body", b""))
            more = message.get("more_body", False)

    async def _too_large(self, send: Send, size: int) -> None:
        error = item_error(
            "limit_exceeded",
            "body",
            f"body: more than {self.limit} bytes (at least {size} sent); limit VAORA_MAX_BODY_BYTES",
        )
        await self._answer(send, error, close=True)

    async def _answer(self, send: Send, error: ItemError, close: bool) -> None:
        response = error_response(error)
        if close:
            response.headers["connection"] = "close"
        if error.code == "unauthorized":
            response.headers["www-authenticate"] = "Bearer"
        await response({"type": "http"}, _no_receive, send)


def _duplicate(raw_headers: Any) -> ItemError | None:
    """Two `Host` or `X-Request-ID` headers are ambiguous (a proxy and the app may read different ones)."""
    for name in SINGLE_HEADERS:
        if sum(1 for key, _ in raw_headers if key == name) > 1:
            return item_error("duplicate_header", name.decode(), f"{name.decode()}: sent more than once")
    return None


async def _no_receive() -> Message:
    return {"type": "http.disconnect"}


def error_response(error: ItemError, retry_after: int | None = None) -> JSONResponse:
    """The JSON answer of an error (with Retry-After when given)."""
    headers = {} if retry_after is None else {"Retry-After": str(retry_after)}
    return JSONResponse({"error": error.to_dict()}, status_code=error.status, headers=headers)
