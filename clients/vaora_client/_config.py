"""Value objects for timeouts, retries and limits, with the module defaults a client starts from."""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass

import httpx

DEFAULT_URL = "http://127.0.0.1:8000"  # `vaora serve` binds here by default (issue 4, "vaora serve")
URL_ENV_VAR = "VAORA_URL"  # read by the adapters and the CLI when no URL is passed
DEFAULT_MAX_CONCURRENCY = 32  # requests in flight per client; also the connection pool size
DEFAULT_MAX_BATCH_SIZE = (
    256  # items per HTTP request; larger batches are split (server caps batch size, issue 4)
)
RETRY_STATUSES_EXCLUDED = frozenset({501, 505})  # 5xx that never get better by asking again (RFC 9110 15.6)
REQUEST_ID_HEADER = "X-Request-ID"  # accepted and echoed by the service (issue 4, "Also")


class UseClientDefault(enum.Enum):
    """Sentinel type: "use the client's setting", as opposed to `None` ("no limit")."""

    USE_CLIENT_DEFAULT = enum.auto()

    def __repr__(self) -> str:
        return "USE_CLIENT_DEFAULT"


USE_CLIENT_DEFAULT = UseClientDefault.USE_CLIENT_DEFAULT


@dataclass(frozen=True, slots=True)
class Timeout:
    """Per-attempt timeouts in seconds; `None` disables one.

    Args:
        read: Longest wait for the response once the request is sent (scoring a big batch takes time).
        connect: Longest wait to open a connection.
        write: Longest wait to send the body.
        pool: Longest wait for a free connection from the pool.
    """

    read: float | None = 60.0
    connect: float | None = 5.0
    write: float | None = 30.0
    pool: float | None = 30.0

    def to_httpx(self, remaining: float | None) -> httpx.Timeout:
        """The httpx timeout, each part clamped to the time left in the call's retry budget."""

        def clamp(value: float | None) -> float | None:
            if remaining is None:
                return value
            return max(0.001, remaining if value is None else min(value, remaining))

        return httpx.Timeout(
            connect=clamp(self.connect), read=clamp(self.read), write=clamp(self.write), pool=clamp(self.pool)
        )


DEFAULT_TIMEOUT = Timeout()


@dataclass(frozen=True, slots=True)
class RetryPolicy:
    """When and how often a call is tried again.

    Retried: connection errors, dropped connections, timeouts, 429 and 5xx (but 501/505). Never any
    other 4xx. The wait before attempt n+1 is uniform in [0, min(backoff_max, backoff_initial * 2**(n-1))]
    ("full jitter"), and at least the server's `Retry-After` (capped at `retry_after_max`).

    Args:
        max_attempts: Attempts in all, the first included (1 disables retries).
        backoff_initial: Cap of the first jittered wait, seconds.
        backoff_max: Cap of any jittered wait, seconds.
        total: Budget for the whole call, waits included, seconds; `None` for no budget. No attempt
            starts, and no wait is begun, that would run past it.
        retry_after_max: Longest `Retry-After` the client honours, seconds.
    """

    max_attempts: int = 5
    backoff_initial: float = 0.25
    backoff_max: float = 8.0
    total: float | None = 120.0
    retry_after_max: float = 30.0

    def __post_init__(self) -> None:
        if self.max_attempts < 1:
            raise ValueError("max_attempts must be at least 1")
        if self.backoff_initial < 0 or self.backoff_max < 0:
            raise ValueError("backoff must be non-negative")

    def retries_status(self, status_code: int) -> bool:
        """True for the statuses worth another attempt."""
        return status_code == 429 or (
            500 <= status_code <= 599 and status_code not in RETRY_STATUSES_EXCLUDED
        )

    def backoff_cap(self, attempt: int) -> float:
        """Upper bound of the jittered wait after attempt number `attempt` (1-based)."""
        return min(self.backoff_max, self.backoff_initial * (2 ** (attempt - 1)))


DEFAULT_RETRY = RetryPolicy()
NO_RETRY = RetryPolicy(max_attempts=1)


def url_from_env(url: str | None) -> str:
    """`url`, else `$VAORA_URL`, else the local default."""
    return url or os.environ.get(URL_ENV_VAR) or DEFAULT_URL
