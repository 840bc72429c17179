"""The adapters' failure policy in one place: which failures are outages, and how item errors are told."""

from __future__ import annotations

import logging
import threading
from collections import Counter

import httpx

from ._config import RETRY_TOTAL_ENV_VAR, URL_ENV_VAR
from .errors import (
    ConnectError,
    ItemError,
    RateLimitedError,
    RequestContext,
    ServerError,
    ServiceUnavailableError,
    TimeoutError,
    TransportError,
    VaoraError,
)

# Failures that say nothing about the request, only that the service is not answering (after retries).
OUTAGES = (TransportError, ServerError, RateLimitedError)


def transport_error(
    error: BaseException | None, context: RequestContext, url: str, *, reached: bool
) -> TransportError:
    """The client's error for a request that got no answer; one the service never answered names the URL."""
    url = url.rstrip("/")
    exc: TransportError
    if isinstance(error, httpx.ConnectTimeout) and not reached:
        exc = TimeoutError(
            f"cannot reach {url}: no connection within the connect timeout; is `vaora serve` running there? "
            f"Check --url / ${URL_ENV_VAR}",
            context=context,
        )
    elif isinstance(error, httpx.TimeoutException):
        exc = TimeoutError(f"timed out: {error!r}", context=context)
    elif isinstance(error, httpx.ConnectError) and not reached:
        exc = ConnectError(
            f"cannot reach {url}: is `vaora serve` running? Check --url / ${URL_ENV_VAR} "
            f"(connection failed: {error})",
            context=context,
        )
    elif isinstance(error, httpx.NetworkError | httpx.RemoteProtocolError):
        exc = ConnectError(f"connection failed: {error!r}", context=context)
    else:
        exc = TransportError(f"transport failed: {error!r}", context=context)
    exc.__cause__ = error
    return exc


def retry_reason(response: httpx.Response | None, error: BaseException | None) -> str:
    """Why an attempt is retried, for the log: the status and the service's error code, or the error."""
    if response is not None:
        try:
            code = response.json().get("error", {}).get("code")
        except (ValueError, AttributeError):
            code = None
        return f"{response.status_code}" + (f" {code}" if code else "")
    return f"{type(error).__name__}: {error}"


def is_outage(error: VaoraError) -> bool:
    """True for no answer, 5xx or 429 on every attempt; False for the caller's own mistakes (4xx)."""
    return isinstance(error, OUTAGES)


def outage(error: VaoraError, items: int, remedy: str) -> ServiceUnavailableError:
    """The adapters' typed outage error, the original as its cause."""
    elapsed = f" for {error.context.elapsed:.0f} s" if error.context else ""
    exc = ServiceUnavailableError(
        f"the reward service gave no usable answer{elapsed} ({type(error).__name__}: {error.message}); "
        f"{items} samples unscored. Training stops rather than learn from made-up rewards. "
        f"Allow a longer outage with {RETRY_TOTAL_ENV_VAR} (seconds), or {remedy}",
        items=items,
        context=error.context,
    )
    exc.__cause__ = error
    return exc


class ItemErrorLog:
    """Counts item errors by code and warns once per code (a bad dataset would otherwise flood the log).

    Args:
        logger: Where the first error of each code is logged.
        outcome: What the adapter gives such a sample, for the message ("0.0", "None").
    """

    def __init__(self, logger: logging.Logger, outcome: str) -> None:
        self.counts: Counter[str] = Counter()
        self._logger = logger
        self._outcome = outcome
        self._lock = threading.Lock()

    def record(self, error: ItemError) -> None:
        """Count one item error; log it if it is the first of its code."""
        code = error.code or "error"
        with self._lock:
            first = code not in self.counts
            self.counts[code] += 1
        if first:
            self._logger.warning(
                "vaora service refused a sample [%s], which gets %s (further [%s] errors are counted, "
                "not logged): %s",
                code,
                self._outcome,
                code,
                error,
            )

    def reset(self) -> None:
        """Forget the counts (and warn again)."""
        with self._lock:
            self.counts.clear()
