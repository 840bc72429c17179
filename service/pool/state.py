"""What the pool shows and takes: its config, its state snapshot (for /readyz and /metrics), its errors.

Any backend standing in for `service.pool.pool.WorkerPool` (e.g. on a cluster) speaks in these types.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

# A worker busy on one item past this share of the item deadline is stuck (stopped, wedged, or on a
# pathological item): /readyz says so, and the items of its chunk it has not started go to the others.
STUCK_FRACTION = 0.5
# Why a worker was replaced (the error code of the item it was on, and a restart reason).
WORKER_CRASHED = "worker_crashed"
ITEM_TIMEOUT = "item_timeout"
NOT_READY = "not_ready"
UNRESPONSIVE = "unresponsive"
MAX_RSS = "max_rss"  # not a fault: a worker grown past its memory bound, replaced between chunks


class QueueFullError(Exception):
    """The pool holds `queue_limit` items already; `retry_after` is a wait estimate in seconds."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.retry_after = retry_after


class PoolClosedError(Exception):
    """The pool is shutting down and accepts nothing new."""


@dataclass(frozen=True, slots=True)
class PoolConfig:
    """Sizes and deadlines of a pool.

    Attributes:
        workers: worker processes.
        item_timeout_s: deadline of one item, from when its worker starts it.
        start_timeout_s: deadline of a worker's preload.
        queue_limit: items accepted and not yet answered; `submit` past it raises QueueFullError.
        chunk_items: most items sent to a worker at once.
        max_rss_bytes: a local worker process past this resident size is replaced between chunks (0: never).
    """

    workers: int
    item_timeout_s: float
    start_timeout_s: float
    queue_limit: int
    chunk_items: int = 16
    max_rss_bytes: int = 0


@dataclass(frozen=True, slots=True)
class WorkerState:
    """One slot as seen from outside: its process id, whether it is ready, what its preload said."""

    slot: int
    pid: int | None
    ready: bool
    busy: bool
    items_done: int
    info: dict[str, Any]
    last_error: str | None
    busy_s: float = 0.0  # how long its current item has been running (0 when idle)


@dataclass(frozen=True, slots=True)
class PoolStats:
    """Counters for /readyz and /metrics."""

    workers: tuple[WorkerState, ...]
    queued: int
    in_flight: int
    restarts: dict[str, int]
    items_done: int
    closing: bool

    @property
    def ready(self) -> bool:
        """Every slot has a preloaded, live worker."""
        return bool(self.workers) and all(w.ready for w in self.workers) and not self.closing
