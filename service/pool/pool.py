"""A supervised pool of worker processes: submit a batch, get its results in input order.

Each worker is a spawned process, preloaded once by an initializer, fed chunks of items over its own
pipe and answering one result per item. Batches wait in a fair queue (`service.pool.fairqueue`): each
request is a lane and chunks are taken from the lanes in turn, so a one-item request behind a
4,000-item one waits for at most one chunk per worker. One thread per worker slot drives it
(`service.pool.slots`): a worker that dies or misses an item's deadline is killed and replaced, that
one item is answered with an error value and the rest of its chunk goes back to the front of the
queue. `concurrent.futures.ProcessPoolExecutor` is not used because one dead worker breaks it for
every caller (BrokenProcessPool).
"""

from __future__ import annotations

import multiprocessing
import threading
import time
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from service.pool.drain import DrainRate, retry_after
from service.pool.fairqueue import FairQueue
from service.pool.process import launch_process
from service.pool.slots import Launcher, Supervisor, WorkerArgs, _Slot
from service.pool.state import (
    ITEM_TIMEOUT,
    MAX_RSS,
    UNRESPONSIVE,
    WORKER_CRASHED,
    PoolClosedError,
    PoolConfig,
    PoolStats,
    QueueFullError,
    WorkerState,
)

__all__ = ["PoolClosedError", "PoolConfig", "PoolStats", "QueueFullError", "WorkerArgs", "WorkerPool", "WorkerState"]

P = TypeVar("P")
R = TypeVar("R")

SHUTTING_DOWN = "shutting_down"
EWMA_ALPHA = 0.05  # weight of the newest item time in the running mean


@dataclass(eq=False)
class _Batch:
    future: Future
    results: list[Any]
    remaining: int
    cancelled: bool = False  # its caller left: its items are dropped, not answered


_Item = tuple[_Batch, int, Any]


class WorkerPool(Supervisor, Generic[P, R]):
    """Runs a module-level `fn(payload) -> result` over batches in supervised worker processes.

    `error_value(code, message)` builds the result of an item the pool itself failed (codes
    `worker_crashed`, `item_timeout`, `shutting_down`, `internal`), so callers see errors as values.
    Both must be picklable module-level functions; so must `initializer`, whose return dict is
    kept as the worker's `info`, and `prepare(payloads)`, called on each chunk before its items
    (to batch work across them; its failures are ignored). `launcher` is the transport: it starts one
    worker and returns (process, connection); the default spawns a local process fed over a pipe
    (`service.pool.ray_pool` starts a Ray actor instead). The slot threads are `service.pool.slots`'.
    """

    def __init__(
        self,
        fn: Callable[[P], R],
        error_value: Callable[[str, str], R],
        config: PoolConfig,
        initializer: Callable[..., dict[str, Any] | None] | None = None,
        initargs: tuple[Any, ...] = (),
        prepare: Callable[[list[P]], None] | None = None,
        launcher: Launcher | None = None,
    ) -> None:
        self._launcher = launcher or (lambda index, work: launch_process(self._ctx, index, work))
        self._fn = fn
        self._prepare = prepare
        self._error_value = error_value
        self._config = config
        self._initializer = initializer
        self._initargs = initargs
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._work = threading.Condition(self._lock)
        self._pending: FairQueue[_Item] = FairQueue()
        self._accepted = 0
        self._items_done = 0
        self._item_seconds = 0.01
        self._drain = DrainRate()
        self._restarts: dict[str, int] = {
            WORKER_CRASHED: 0, ITEM_TIMEOUT: 0, UNRESPONSIVE: 0, "start_failed": 0, MAX_RSS: 0}
        self._measures_rss = launcher is None  # a local process: its memory can be read here
        self._slots = [_Slot(i) for i in range(config.workers)]
        self._threads: list[threading.Thread] = []
        self._closing = False
        self._stopped = threading.Event()
        self._last_ready = time.monotonic()  # last time any worker was ready (or the pool started)

    def start(self) -> None:
        """Start every worker slot (returns at once; `stats().ready` tells when all are preloaded)."""
        for slot in self._slots:
            thread = threading.Thread(
                target=self._run_slot, args=(slot,), name=f"pool-slot-{slot.index}", daemon=True
            )
            thread.start()
            self._threads.append(thread)
        watchdog = threading.Thread(target=self._watchdog, name="pool-watchdog", daemon=True)
        watchdog.start()
        self._threads.append(watchdog)

    def submit(self, payloads: Sequence[P], keys: Sequence[Hashable] | None = None) -> Future:
        """Queue a batch; the Future resolves to the results list, in the order of `payloads`.

        Items with equal `keys` are sent to a worker together (so per-worker caches see repeats).

        Raises:
            QueueFullError: the batch does not fit under `queue_limit`.
            PoolClosedError: the pool is shutting down.
        """
        future: Future = Future()
        n = len(payloads)
        if n == 0:
            future.set_result([])
            return future
        order: Sequence[int] = range(n)
        if keys is not None:
            order = sorted(range(n), key=lambda i: str(keys[i]))
        batch = _Batch(future, [None] * n, n)
        future.vaora_batch = batch  # type: ignore[attr-defined]  # for `cancel`
        with self._work:
            if self._closing:
                raise PoolClosedError("the pool is shutting down")
            if self._accepted + n > self._config.queue_limit:
                raise QueueFullError(
                    f"queue full: {self._accepted} items waiting, limit {self._config.queue_limit} "
                    f"(VAORA_QUEUE_LIMIT)",
                    self._retry_after_locked(self._accepted + n - self._config.queue_limit),
                )
            self._pending.push(batch, [(batch, i, payloads[i]) for i in order])
            self._accepted += n
            self._work.notify_all()
        return future

    def cancel(self, future: Future) -> int:
        """Drop a submitted batch (its caller left): its queued items at once, and each of its chunks a
        worker runs at that chunk's next item boundary (the item running finishes; its answer is dropped).
        Returns the queued items dropped."""
        batch = getattr(future, "vaora_batch", None)
        if batch is None:
            return 0
        with self._work:
            batch.cancelled = True
            dropped = self._pending.remove_lane(batch)
            self._accepted -= dropped
            batch.remaining -= dropped
            for slot in self._slots:
                if slot.chunk and slot.chunk[0][0] is batch:
                    self._stop_chunk_locked(slot)
        future.cancel()
        return dropped

    def stats(self) -> PoolStats:
        """A snapshot of the pool's state."""
        with self._lock:
            now = time.monotonic()
            workers = tuple(
                WorkerState(
                    slot=s.index,
                    pid=None if s.process is None else s.process.pid,
                    ready=s.ready,
                    busy=s.busy,
                    items_done=s.items_done,
                    info=dict(s.info),
                    last_error=s.last_error,
                    busy_s=self._busy_seconds(s, now),
                )
                for s in self._slots
            )
            return PoolStats(
                workers=workers,
                queued=len(self._pending),
                in_flight=self._accepted - len(self._pending),
                restarts=dict(self._restarts),
                items_done=self._items_done,
                closing=self._closing,
            )

    def close(self, timeout: float = 30.0) -> None:
        """Stop accepting, finish what was accepted (up to `timeout` s), then stop the workers."""
        with self._work:
            self._closing = True
            self._work.notify_all()
        end = time.monotonic() + timeout
        *slots, watchdog = self._threads or [None]
        for thread in slots:
            thread.join(max(0.0, end - time.monotonic()))
        self._stopped.set()
        if watchdog is not None:
            watchdog.join(1.0)
        with self._work:
            leftovers = self._pending.drain()
        for item in leftovers:
            self._deliver(
                item, self._error_value(SHUTTING_DOWN, "the service shut down before this item ran")
            )
        for slot in self._slots:
            self._kill(slot)

    def _finished(self) -> bool:
        with self._lock:
            return self._stopped.is_set() or (self._closing and not self._pending)

    def _put_back_locked(self, items: list[_Item]) -> None:
        """Items taken from one batch and not run go back to the front of its lane (dropped when it was
        cancelled meanwhile). The caller holds the lock."""
        if not items:
            return
        batch = items[0][0]
        if batch.cancelled:
            batch.remaining -= len(items)
            self._accepted -= len(items)
            return
        self._pending.put_back(batch, items)
        self._work.notify_all()

    def _deliver(self, item: _Item, result: Any) -> None:
        batch, index, _ = item
        with self._lock:
            if not batch.cancelled:
                batch.results[index] = result
            batch.remaining -= 1
            self._accepted -= 1
            self._items_done += 1
            self._drain.record(time.monotonic())
            done = batch.remaining == 0
        if done and not batch.future.done():
            batch.future.set_result(batch.results)

    def _record_time(self, seconds: float) -> None:
        with self._lock:
            self._item_seconds += EWMA_ALPHA * (seconds - self._item_seconds)

    def _retry_after_locked(self, excess: int) -> int:
        """Seconds until `excess` more items have been answered: at the measured drain rate, else (nothing
        answered lately) at the mean item time over the workers."""
        fallback = len(self._slots) / self._item_seconds
        return retry_after(excess, self._drain.per_second(time.monotonic()), fallback)
