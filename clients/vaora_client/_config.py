"""Value objects for timeouts, retries and limits, with the module defaults a client starts from."""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass, field

import httpx

DEFAULT_URL = "http://127.0.0.1:8000"  # where `vaora serve` binds by default (docs/api.md)
URL_ENV_VAR = "VAORA_URL"  # read by the adapters and the CLI when no URL is passed
DEFAULT_MAX_CONCURRENCY = 32  # requests in flight per client; also the connection pool size
DEFAULT_MAX_BATCH_SIZE = 256  # items per HTTP request at most; the server's advertised limits may cut it
RETRY_STATUSES_EXCLUDED = frozenset({501, 505})  # 5xx that never get better by asking again (RFC 9110 15.6)
REQUEST_ID_HEADER = "X-Request-ID"  # accepted and echoed by the service, logged on both sides
RETRY_TOTAL_ENV_VAR = "VAORA_RETRY_TOTAL_S"  # the outage budget, read where a client is made
API_KEY_ENV_VAR = "VAORA_API_KEY"  # the bearer key sent when none is passed (the server's own variable)
# Before the service has answered once, a refused or unreachable connection is a wrong URL or a server
# that is not running far more often than an outage: such a call ends after this many seconds.
DEFAULT_FIRST_CONTACT_S = 5.0
# Ten minutes: long enough for a reward server to be restarted (pool start-up preloads every task and the
# expert in each worker), short enough that a dead server stops a training run the same hour.
DEFAULT_RETRY_TOTAL_S = 600.0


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

    The default is the outage policy: keep trying for `$VAORA_RETRY_TOTAL_S` seconds (600 when unset),
    with no cap on the number of attempts, so a reward server that restarts does not stop training.

    Args:
        max_attempts: Attempts in all, the first included (1 disables retries); None for no cap
            (the time budget still ends the call).
        backoff_initial: Cap of the first jittered wait, seconds.
        backoff_max: Cap of any jittered wait, seconds.
        total: Budget for the whole call, waits included, seconds; `None` for no budget. No attempt
            starts, and no wait is begun, that would run past it.
        retry_after_max: Longest `Retry-After` the client honours, seconds.
        first_contact: Until the service has answered once (any status), connection errors end a call
            after this many seconds ("cannot reach URL"); `total` applies from the first answer on.
            None: `total` from the start.
    """

    max_attempts: int | None = None
    backoff_initial: float = 0.25
    backoff_max: float = 10.0
    total: float | None = field(default_factory=lambda: retry_total_from_env())
    retry_after_max: float = 60.0
    first_contact: float | None = DEFAULT_FIRST_CONTACT_S

    def __post_init__(self) -> None:
        if self.max_attempts is not None and self.max_attempts < 1:
            raise ValueError("max_attempts must be at least 1")
        if self.max_attempts is None and self.total is None:
            raise ValueError("give max_attempts or total: a policy with neither would retry forever")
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


    def out_of_attempts(self, attempts: int) -> bool:
        """True when `attempts` attempts use up `max_attempts`."""
        return self.max_attempts is not None and attempts >= self.max_attempts


def retry_total_from_env() -> float:
    """`$VAORA_RETRY_TOTAL_S` as seconds (600 when unset); a bad value is an error, not a silent default."""
    raw = os.environ.get(RETRY_TOTAL_ENV_VAR, "").strip()
    if not raw:
        return DEFAULT_RETRY_TOTAL_S
    try:
        seconds = float(raw)
    except ValueError:
        raise ValueError(f"{RETRY_TOTAL_ENV_VAR}={raw!r} is not a number of seconds") from None
    if not seconds >= 0:
        raise ValueError(f"{RETRY_TOTAL_ENV_VAR}={raw!r} must be a non-negative number of seconds")
    return seconds


DEFAULT_RETRY = RetryPolicy()  # as the environment was at import; clients made later read it again
NO_RETRY = RetryPolicy(max_attempts=1, total=None)


def url_from_env(url: str | None) -> str:
    """`url`, else `$VAORA_URL`, else the local default."""
    return url or os.environ.get(URL_ENV_VAR) or DEFAULT_URL


def api_key_from_env(api_key: str | None) -> str | None:
    """`api_key`, else the first key of `$VAORA_API_KEY` (the server's comma-separated list), else None."""
    raw = api_key if api_key is not None else os.environ.get(API_KEY_ENV_VAR, "")
    keys = [k.strip() for k in raw.split(",") if k.strip()]
    return keys[0] if keys else None
