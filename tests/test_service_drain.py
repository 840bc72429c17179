"""Retry-After from the queue's measured drain rate: the time until the refused request would fit."""

from __future__ import annotations

import threading
import time

import pytest

from service.pool.drain import RETRY_AFTER_MAX_S, DrainRate, retry_after
from service.pool.pool import WorkerPool
from service.pool.state import PoolConfig, QueueFullError
from service.pool.worker import PING, PONG


def test_the_rate_is_the_recent_answers_over_their_span() -> None:
    drain = DrainRate(window_s=10)
    assert drain.per_second(0.0) is None  # nothing measured
    for k in range(51):  # one answer every 0.2 s from t=100 to t=110: 5 items/s
        drain.record(100 + 0.2 * k)
    assert drain.per_second(110.0) == pytest.approx(5.0)
    # 20 s later the old answers have left the window: nothing is measured any more
    assert drain.per_second(130.0) is None


def test_retry_after_is_the_excess_over_the_rate_rounded_up_and_capped() -> None:
    assert retry_after(8, 5.0, 1.0) == 2  # 8 items at 5/s: 1.6 s -> 2
    assert retry_after(1, 500.0, 1.0) == 1  # never 0
    assert retry_after(10, None, 2.0) == 5  # the fallback rate when nothing was measured
    assert retry_after(10_000, 5.0, 1.0) == RETRY_AFTER_MAX_S


class _PacedWorker:
    """A thread-backed worker whose answers the test releases one at a time (so the drain is known)."""

    def __init__(self) -> None:
        self.pid, self.exitcode = 4242, None
        self.release = threading.Semaphore(0)
        self._chunk: list[int] = []
        self._ping = False
        self._ready = True

    def is_alive(self) -> bool:
        return True

    def kill(self) -> None:
        return None

    def join(self, timeout: float | None = None) -> None:
        return None

    def send(self, chunk: object) -> None:
        if chunk == PING:
            self._ping = True
        elif isinstance(chunk, list):
            self._chunk = list(chunk)

    def poll(self, timeout: float | None = None) -> bool:
        if self._ready or self._ping:
            return True
        return bool(self._chunk) and self.release.acquire(timeout=timeout)

    def recv(self) -> object:
        if self._ready:
            self._ready = False
            return ("ready", {"pid": self.pid})
        if self._ping:
            self._ping = False
            return PONG
        return self._chunk.pop(0)

    def close(self) -> None:
        return None


def test_a_small_request_behind_a_long_queue_is_told_the_time_it_lacks() -> None:
    worker = _PacedWorker()
    config = PoolConfig(workers=1, item_timeout_s=60, start_timeout_s=10, queue_limit=400, chunk_items=8)
    pool = WorkerPool(lambda x: x, lambda code, message: code, config, launcher=lambda i, w: (worker, worker))
    pool.start()
    try:
        future = pool.submit(list(range(400)))  # the queue is full
        for _ in range(40):  # 40 answers, 20 ms apart: ~50 items/s measured
            worker.release.release()
            time.sleep(0.02)
        end = time.monotonic() + 10
        while pool.stats().items_done < 40:
            assert time.monotonic() < end
            time.sleep(0.01)
        with pytest.raises(QueueFullError) as small:
            pool.submit(list(range(48)))  # lacks 8 items once 40 are out: well under 1 s at 50/s
        with pytest.raises(QueueFullError) as large:
            pool.submit(list(range(400)))  # lacks 360: ~7 s
        # an estimate over the whole backlog (360 waiting) would say the same for both
        assert small.value.retry_after == 1
        assert 2 <= large.value.retry_after < RETRY_AFTER_MAX_S
        for _ in range(360):
            worker.release.release()
        assert future.result(timeout=30) == list(range(400))
    finally:
        pool.close()
