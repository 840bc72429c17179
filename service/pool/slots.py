"""The supervision half of `service.pool.pool.WorkerPool`: one thread per worker slot starts its worker,
feeds it chunks, and replaces it when it dies, hangs past an item's deadline or stops answering pings.

`Supervisor` holds the slot threads' code; `WorkerPool` inherits it and owns the state it works on
(the lock, the fair queue, the slots) and the delivery of results (`_deliver`, `_put_back_locked`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any

from service.pool.process import rss_bytes
from service.pool.state import ITEM_TIMEOUT, MAX_RSS, UNRESPONSIVE, WORKER_CRASHED
from service.pool.watchdog import Watchdog
from service.pool.worker import INTERNAL, PING, PONG, Stopped

RESPAWN_BACKOFF_S = (0.5, 1.0, 2.0, 5.0, 10.0)  # waits between failed starts of one slot
IDLE_CHECK_S = 0.5  # how often an idle slot checks that its worker is still alive
# An idle worker is asked to answer this often, so one that was stopped (SIGSTOP) or wedged while idle
# shows as stuck in /readyz and is replaced at the item deadline, before any item is sent to it.
PING_EVERY_S = 5.0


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
    chunk: list[Any] | None = None  # the chunk its worker holds (None: idle)
    chunk_no: int = 0  # chunks sent to this worker, which counts them too (`PipeEnd.stop_chunk`)
    at: int = 0  # the index in `chunk` whose answer is awaited
    keep: int = 0  # chunk[keep:] went back to the queue (the worker was stuck): its answers are not used


_Item = tuple[Any, int, Any]  # (its batch, its index in the batch, its payload)
_PING: Any = object()  # what `_take` returns when an idle worker is due a ping
# What a launcher hands a new worker: (fn, error_value, initializer, initargs, prepare).
WorkerArgs = tuple[Any, Any, Any, tuple[Any, ...], Any]
# Starts worker `index` with those; returns (process, connection): the process has pid, is_alive(),
# kill(), join(timeout) and exitcode, the connection send(), poll(timeout), recv() and close(), with
# EOFError/OSError once the worker is gone (as multiprocessing's Process and Connection do). A connection
# may also have `stop_chunk(n)` (`service.pool.process.PipeEnd`); without it a stopped chunk runs to its
# end and the answers of the items nobody waits for any more are dropped.
Launcher = Callable[[int, WorkerArgs], tuple[Any, Any]]


class Supervisor(Watchdog):
    """The slot threads and the watchdog of a `WorkerPool` (mixed into it; see the module docstring).

    They work on the pool's `_lock`/`_work` (its condition), `_pending` (the fair queue), `_slots`,
    `_config`, `_restarts` and `_stopped`, and hand results back through its `_deliver` and
    `_put_back_locked`.
    """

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
            slot.chunk, slot.chunk_no = None, 0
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
            try:
                conn.send([payload for _, _, payload in chunk])
            except (EOFError, OSError):  # dead before it started this chunk: nothing ran, so nothing fails
                # (a pipe to a dead process raises OSError; a Ray actor found dead only now, EOFError)
                with self._work:
                    self._put_back_locked(chunk)
                    self._end_chunk_locked(slot)
                self._note_idle_death(slot)
                return
            except Exception as exc:  # not picklable, so nothing was sent: its items fail, the worker is fine
                with self._lock:
                    slot.chunk_no -= 1
                    self._end_chunk_locked(slot)
                for item in chunk:
                    self._deliver(item, self._error_value(INTERNAL, f"cannot send item: {exc}"))
                continue
            if not self._run_chunk(slot, conn, chunk):
                return
            if self._grown(slot):  # between chunks: nothing is running, so nothing is lost
                self._stop_worker(slot)
                with self._lock:
                    self._restarts[MAX_RSS] += 1
                return

    def _grown(self, slot: _Slot) -> bool:
        """The slot's worker is past `max_rss_bytes` (a local process; a remote one is not measured)."""
        limit = self._config.max_rss_bytes
        if limit <= 0 or not self._measures_rss or slot.process is None:
            return False
        rss = rss_bytes(slot.process.pid)
        return rss is not None and rss > limit

    def _run_chunk(self, slot: _Slot, conn: Connection, chunk: list[_Item]) -> bool:
        """Deliver each answer as the worker sends it, until the chunk ends (all answered, or the worker
        stopped it); False when the worker died or missed a deadline (it was replaced)."""
        received = 0
        while received < len(chunk):
            started = time.monotonic()
            with self._lock:
                slot.at = received
                slot.deadline = started + self._config.item_timeout_s
            try:
                arrived = conn.poll(max(0.0, slot.deadline - time.monotonic()))
                result = conn.recv() if arrived else None
            except (EOFError, OSError):
                arrived, result = None, None
            if not arrived:
                if arrived is False:
                    slot.kill_reason = slot.kill_reason or ITEM_TIMEOUT
                self._fail_and_requeue(slot, chunk, received)
                return False
            if isinstance(result, Stopped):
                break
            self._record_time(time.monotonic() - started)
            with self._lock:
                mine = received < slot.keep  # else it went back to the queue; its other run answers it
                slot.items_done += mine
            if mine:
                self._deliver(chunk[received], result)
            received += 1
        with self._work:
            self._put_back_locked(chunk[received : slot.keep])  # stopped early: what it never started
            self._end_chunk_locked(slot)
        return True

    def _end_chunk_locked(self, slot: _Slot) -> None:
        slot.busy, slot.chunk = False, None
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
            chunk = self._pending.take(max(1, min(self._config.chunk_items, share)))
            # Taken and owned in one step, so a cancel finds each item either queued or held by a slot.
            slot.chunk, slot.chunk_no, slot.at, slot.keep = chunk, slot.chunk_no + 1, 0, len(chunk)
            slot.busy, slot.deadline = True, time.monotonic() + self._config.item_timeout_s
            return chunk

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
        """The worker died or hung on chunk[k]: kill it, fail that item, put the rest back in front.

        An item at or past `slot.keep` already went back to the queue (the worker was stuck before it
        started it), so another run answers it: it is not failed here, or it would be answered twice."""
        reason = slot.kill_reason or WORKER_CRASHED
        process = slot.process
        self._kill(slot)
        code = None if process is None else process.exitcode
        with self._work:
            mine = k < slot.keep
            self._restarts[reason] = self._restarts.get(reason, 0) + 1
            slot.last_error = f"{reason} (exit code {code})"
            self._put_back_locked(chunk[k + 1 : slot.keep])
            self._end_chunk_locked(slot)
        if not mine:
            return
        if reason == ITEM_TIMEOUT:
            message = (
                f"the worker did not finish this item within {self._config.item_timeout_s:g} s "
                f"(VAORA_ITEM_TIMEOUT_S); it was replaced"
            )
        else:
            message = f"the worker running this item died (exit code {code}); it was replaced"
        self._deliver(chunk[k], self._error_value(reason, message))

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
