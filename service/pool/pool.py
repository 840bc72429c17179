"""A supervised pool of worker processes: submit a batch, get its results in input order.

Each worker is a spawned process, preloaded once by an initializer, fed chunks of items over its own
pipe and answering one result per item. Batches wait in a fair queue (`service.pool.fairqueue`): each
request is a lane and chunks are taken from the lanes in turn, so a one-item request behind a
4,000-item one waits for at most one chunk per worker. One thread per worker slot drives it: a worker that dies or
misses an item's deadline is killed and replaced, that one item is answered with an error value and
the rest of its chunk goes back to the front of the queue. `concurrent.futures.ProcessPoolExecutor`
is not used because one dead worker breaks it for every caller (BrokenProcessPool).
"""

from __future__ import annotations

import math
import multiprocessing
import threading
import time
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Generic, TypeVar

from service.pool.fairqueue import FairQueue
from service.pool.state import PoolClosedError, PoolConfig, PoolStats, QueueFullError, WorkerState
from service.pool.worker import INTERNAL, PING, PONG, worker_main

__all__ = ["PoolClosedError", "PoolConfig", "PoolStats", "QueueFullError", "WorkerPool", "WorkerState"]

P = TypeVar("P")
R = TypeVar("R")

WORKER_CRASHED = "worker_crashed"
ITEM_TIMEOUT = "item_timeout"
SHUTTING_DOWN = "shutting_down"
NOT_READY = "not_ready"
RESPAWN_BACKOFF_S = (0.5, 1.0, 2.0, 5.0, 10.0)  # waits between failed starts of one slot
IDLE_CHECK_S = 0.5  # how often an idle slot checks that its worker is still alive
# An idle worker is asked to answer this often, so one that was stopped (SIGSTOP) or wedged while idle
# shows as stuck in /readyz and is replaced at the item deadline, before any item is sent to it.
PING_EVERY_S = 5.0
UNRESPONSIVE = "unresponsive"
WATCHDOG_PERIOD_S = 0.25  # how often deadlines are checked while a slot thread is blocked in send
RETRY_AFTER_MAX_S = 60  # cap of the Retry-After estimate
EWMA_ALPHA = 0.05  # weight of the newest item time in the running mean


@dataclass(eq=False)
class _Batch:
    future: Future
    results: list[Any]
    remaining: int


@dataclass(eq=False)
class _Slot:
    index: int
    process: Any = None
    conn: Connection | None = None
    ready: bool = False
    busy: bool = False
    deadline: float = math.inf
    kill_reason: str | None = None
    items_done: int = 0
    info: dict[str, Any] = field(default_factory=dict)
    last_error: str | None = None


_Item = tuple[_Batch, int, Any]
_PING: Any = object()  # what `_take` returns when an idle worker is due a ping
# What a launcher hands a new worker: (fn, error_value, initializer, initargs, prepare).
WorkerArgs = tuple[Any, Any, Any, tuple[Any, ...], Any]
# Starts worker `index` with those; returns (process, connection): the process has pid, is_alive(),
# kill(), join(timeout) and exitcode, the connection send(), poll(timeout), recv() and close(), with
# EOFError/OSError once the worker is gone (as multiprocessing's Process and Connection do).
Launcher = Callable[[int, WorkerArgs], tuple[Any, Any]]


class WorkerPool(Generic[P, R]):
    """Runs a module-level `fn(payload) -> result` over batches in supervised worker processes.

    `error_value(code, message)` builds the result of an item the pool itself failed (codes
    `worker_crashed`, `item_timeout`, `shutting_down`, `internal`), so callers see errors as values.
    Both must be picklable module-level functions; so must `initializer`, whose return dict is
    kept as the worker's `info`, and `prepare(payloads)`, called on each chunk before its items
    (to batch work across them; its failures are ignored). `launcher` is the transport: it starts one
    worker and returns (process, connection); the default spawns a local process fed over a pipe
    (`service.pool.ray_pool` starts a Ray actor instead).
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
        self._launcher = launcher or self._launch_process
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
        self._restarts: dict[str, int] = {WORKER_CRASHED: 0, ITEM_TIMEOUT: 0, UNRESPONSIVE: 0, "start_failed": 0}
        self._slots = [_Slot(i) for i in range(config.workers)]
        self._threads: list[threading.Thread] = []
        self._closing = False
        self._stopped = threading.Event()
        self._last_ready = time.monotonic()  # last time any worker was ready (or the pool started)

    # ----------------------------------------------------------------- public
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
                    self._retry_after_locked(),
                )
            self._pending.push(batch, [(batch, i, payloads[i]) for i in order])
            self._accepted += n
            self._work.notify_all()
        return future

    def cancel(self, future: Future) -> int:
        """Drop the queued items of a submitted batch (its caller left); chunks already sent to a worker
        finish (at most `chunk_items` items each) and their results are dropped. Returns items dropped."""
        batch = getattr(future, "vaora_batch", None)
        if batch is None:
            return 0
        with self._work:
            dropped = self._pending.remove_lane(batch)
            self._accepted -= dropped
            batch.remaining -= dropped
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

    # ---------------------------------------------------------------- slots
    def _run_slot(self, slot: _Slot) -> None:
        failures = 0
        while not self._finished():
            if not self._spawn(slot):
                failures += 1
                with self._lock:
                    self._restarts["start_failed"] += 1
                self._stopped.wait(RESPAWN_BACKOFF_S[min(failures, len(RESPAWN_BACKOFF_S)) - 1])
                continue
            failures = 0
            self._serve(slot)
        self._stop_worker(slot)

    def _finished(self) -> bool:
        with self._lock:
            return self._stopped.is_set() or (self._closing and not self._pending)

    def _launch_process(self, index: int, work: WorkerArgs) -> tuple[Any, Any]:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=worker_main, args=(child, *work), name=f"vaora-worker-{index}", daemon=True
        )
        process.start()
        child.close()
        return process, parent

    def _spawn(self, slot: _Slot) -> bool:
        work = (self._fn, self._error_value, self._initializer, self._initargs, self._prepare)
        try:
            process, parent = self._launcher(slot.index, work)
        except Exception as exc:  # e.g. the cluster refused the worker: a failed start, retried
            with self._lock:
                slot.last_error = f"worker start failed: {type(exc).__name__}: {exc}"
            return False
        with self._lock:
            slot.process, slot.conn, slot.ready, slot.kill_reason = process, parent, False, None
        try:
            if not parent.poll(self._config.start_timeout_s):
                raise TimeoutError(f"no ready signal within {self._config.start_timeout_s} s")
            kind, info = parent.recv()
            if kind != "ready":
                raise RuntimeError(str(info))
        except (EOFError, OSError, TimeoutError, RuntimeError) as exc:
            with self._lock:
                slot.last_error = f"worker start failed: {exc}"
            self._kill(slot)
            return False
        with self._lock:
            slot.ready, slot.info, slot.last_error = True, dict(info), None
        return True

    def _serve(self, slot: _Slot) -> None:
        """Feed chunks to the slot's live worker until it dies, hangs, or the pool drains."""
        assert slot.conn is not None
        conn = slot.conn
        while True:
            chunk = self._take(slot)
            if chunk is _PING:
                if not self._ping(slot, conn):
                    return
                continue
            if not chunk:  # None: drained; []: the idle worker died, respawn it
                if chunk is not None:
                    self._note_idle_death(slot)
                return
            with self._lock:
                slot.busy = True
                slot.deadline = time.monotonic() + self._config.item_timeout_s
            try:
                conn.send([payload for _, _, payload in chunk])
            except OSError:  # dead before it started this chunk: nothing ran, so nothing fails
                self._requeue(chunk)
                self._note_idle_death(slot)
                return
            except Exception as exc:  # not picklable: every item of the chunk fails, the worker is fine
                with self._lock:
                    slot.busy = False
                    slot.deadline = math.inf
                for item in chunk:
                    self._deliver(item, self._error_value(INTERNAL, f"cannot send item: {exc}"))
                continue
            for k, item in enumerate(chunk):
                started = time.monotonic()
                with self._lock:
                    slot.deadline = started + self._config.item_timeout_s
                try:
                    arrived = conn.poll(max(0.0, slot.deadline - time.monotonic()))
                    result = conn.recv() if arrived else None
                except (EOFError, OSError):
                    arrived, result = None, None
                if not arrived:
                    if arrived is False:
                        slot.kill_reason = slot.kill_reason or ITEM_TIMEOUT
                    self._fail_and_requeue(slot, chunk, k)
                    return
                self._record_time(time.monotonic() - started)
                with self._lock:
                    slot.items_done += 1
                self._deliver(item, result)
            with self._lock:
                slot.busy = False
                slot.deadline = math.inf

    def _take(self, slot: _Slot) -> list[_Item] | None:
        """The next chunk (a share of the queue, at most `chunk_items`); None: drained; []: worker died;
        `_PING`: idle for PING_EVERY_S, time to check the worker answers."""
        idle_since = time.monotonic()
        with self._work:
            while not self._pending:
                if self._closing or self._stopped.is_set():
                    return None
                if slot.process is None or not slot.process.is_alive():
                    return []
                if time.monotonic() - idle_since >= PING_EVERY_S:
                    return _PING
                self._work.wait(IDLE_CHECK_S)
            share = math.ceil(len(self._pending) / max(1, len(self._slots)))
            return self._pending.take(max(1, min(self._config.chunk_items, share)))

    def _ping(self, slot: _Slot, conn: Connection) -> bool:
        """Ask an idle worker to answer within the item deadline; one that does not is replaced."""
        with self._lock:
            slot.busy = True
            slot.deadline = time.monotonic() + self._config.item_timeout_s
        try:
            conn.send(PING)
            alive = conn.poll(self._config.item_timeout_s) and conn.recv() == PONG
        except (EOFError, OSError):
            alive = False
        with self._lock:
            slot.busy = False
            slot.deadline = math.inf
        if not alive:
            process = slot.process
            self._kill(slot)
            with self._lock:
                self._restarts[UNRESPONSIVE] += 1
                slot.last_error = (
                    f"idle worker (pid {None if process is None else process.pid}) did not answer within "
                    f"{self._config.item_timeout_s:g} s (stopped or hung); it was replaced"
                )
        return alive

    def _requeue(self, chunk: list[_Item]) -> None:
        with self._work:
            self._pending.put_back(chunk[0][0], chunk)
            self._work.notify_all()

    def _busy_seconds(self, slot: _Slot, now: float) -> float:
        """Seconds the slot's current item has run: its deadline is item_timeout_s after it started."""
        if not slot.busy or slot.deadline == math.inf:
            return 0.0
        return max(0.0, now - (slot.deadline - self._config.item_timeout_s))

    def _note_idle_death(self, slot: _Slot) -> None:
        process = slot.process
        self._kill(slot)
        with self._lock:
            self._restarts[WORKER_CRASHED] = self._restarts.get(WORKER_CRASHED, 0) + 1
            slot.last_error = (
                f"worker died while idle (exit code {None if process is None else process.exitcode})"
            )

    def _fail_and_requeue(self, slot: _Slot, chunk: list[_Item], k: int) -> None:
        """The worker died or hung on chunk[k]: kill it, fail that item, put the rest back in front."""
        reason = slot.kill_reason or WORKER_CRASHED
        process = slot.process
        self._kill(slot)
        code = None if process is None else process.exitcode
        with self._work:
            self._restarts[reason] = self._restarts.get(reason, 0) + 1
            slot.last_error = f"{reason} (exit code {code})"
            self._pending.put_back(chunk[k][0], chunk[k + 1 :])
            self._work.notify_all()
        if reason == ITEM_TIMEOUT:
            message = (
                f"the worker did not finish this item within {self._config.item_timeout_s:g} s "
                f"(VAORA_ITEM_TIMEOUT_S); it was replaced"
            )
        else:
            message = f"the worker running this item died (exit code {code}); it was replaced"
        self._deliver(chunk[k], self._error_value(reason, message))

    def _deliver(self, item: _Item, result: Any) -> None:
        batch, index, _ = item
        with self._lock:
            batch.results[index] = result
            batch.remaining -= 1
            self._accepted -= 1
            self._items_done += 1
            done = batch.remaining == 0
        if done and not batch.future.done():
            batch.future.set_result(batch.results)

    def _record_time(self, seconds: float) -> None:
        with self._lock:
            self._item_seconds += EWMA_ALPHA * (seconds - self._item_seconds)

    def _retry_after_locked(self) -> int:
        wait = self._accepted * self._item_seconds / max(1, len(self._slots))
        return int(min(RETRY_AFTER_MAX_S, max(1, math.ceil(wait))))

    # -------------------------------------------------------------- processes
    def _watchdog(self) -> None:
        """Kill a worker past its deadline even when its slot thread is blocked writing to it."""
        while not self._stopped.wait(WATCHDOG_PERIOD_S):
            now = time.monotonic()
            self._fail_if_no_workers(now)
            for slot in self._slots:
                with self._lock:
                    late = slot.busy and now > slot.deadline + WATCHDOG_PERIOD_S
                    if late:
                        slot.kill_reason = ITEM_TIMEOUT
                if late:
                    self._kill(slot, join=False)

    def _fail_if_no_workers(self, now: float) -> None:
        """Fail queued items once no worker has been able to start for the start timeout."""
        with self._lock:
            if any(slot.ready for slot in self._slots):
                self._last_ready = now
                return
            if now - self._last_ready <= self._config.start_timeout_s or not self._pending:
                return
            stranded = self._pending.drain()
            reason = next((s.last_error for s in self._slots if s.last_error), "workers not started")
        for item in stranded:
            self._deliver(
                item,
                self._error_value(
                    NOT_READY, f"no worker could start within {self._config.start_timeout_s:g} s ({reason})"
                ),
            )

    def _stop_worker(self, slot: _Slot) -> None:
        if slot.conn is not None:
            try:
                slot.conn.send(None)
            except (OSError, ValueError):
                pass
        if slot.process is not None:
            slot.process.join(2.0)
        self._kill(slot)

    def _kill(self, slot: _Slot, join: bool = True) -> None:
        with self._lock:
            slot.ready = slot.busy = False
            slot.deadline = math.inf
            process = slot.process
        if process is None:
            return
        if process.is_alive():
            process.kill()
        if join:
            process.join(5.0)
            if slot.conn is not None:
                slot.conn.close()
