"""The pool's watchdog thread: deadlines, stuck workers and a pool that cannot start any worker.

A mixin of `service.pool.slots.Supervisor`, on the same state (see there): it kills a worker past its
item deadline even while its slot thread is blocked writing to it, hands the unstarted items of a stuck
worker's chunk to the others, and fails queued items once no worker has started for the start timeout.
"""

from __future__ import annotations

import time
from typing import Any

from service.pool.state import ITEM_TIMEOUT, NOT_READY, STUCK_FRACTION

WATCHDOG_PERIOD_S = 0.25  # how often deadlines are checked while a slot thread is blocked in send


class Watchdog:
    """The watchdog thread's code (`_watchdog`) and the chunk stop both it and `cancel` use."""

    def _watchdog(self) -> None:
        """Kill a worker past its deadline even when its slot thread is blocked writing to it."""
        while not self._stopped.wait(WATCHDOG_PERIOD_S):
            now = time.monotonic()
            self._fail_if_no_workers(now)
            self._hand_off_stuck(now)
            for slot in self._slots:
                with self._lock:
                    late = slot.busy and now > slot.deadline + WATCHDOG_PERIOD_S
                    if late:
                        slot.kill_reason = ITEM_TIMEOUT
                if late:
                    self._kill(slot, join=False)

    def _hand_off_stuck(self, now: float) -> None:
        """A worker on one item past the stuck threshold (stopped, wedged, a pathological item) gives the
        items of its chunk it has not started back to the queue, for the other workers; it is told to end
        the chunk after the item it is on (and is replaced if that misses the item deadline)."""
        stuck_after = self._config.item_timeout_s * STUCK_FRACTION
        with self._work:
            for slot in self._slots:
                if slot.chunk is None or self._busy_seconds(slot, now) <= stuck_after:
                    continue
                rest = slot.chunk[slot.at + 1 : slot.keep]
                if rest:
                    slot.keep = slot.at + 1
                    self._put_back_locked(rest)
                    self._stop_chunk_locked(slot)

    def _stop_chunk_locked(self, slot: Any) -> None:
        stop = getattr(slot.conn, "stop_chunk", None)  # a transport without it runs the chunk out
        if stop is not None:
            stop(slot.chunk_no)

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
