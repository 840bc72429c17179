"""The pool's launcher seam (`service.pool.slots.Launcher`) with a transport whose workers are threads.

The contract says a connection raises EOFError *or* OSError once its worker is gone, at any call. A
pipe to a dead process raises OSError at `send`; a Ray actor that died while idle can look alive to
the slot's idle check and raise EOFError only at `send`. Either way nothing of the chunk ran, so no
item may fail: the chunk goes back to the queue and a new worker takes the slot.
"""

from __future__ import annotations

import queue
import threading
import time
from typing import Any

from service.pool.pool import WorkerPool
from service.pool.state import PoolConfig
from service.pool.worker import PING, PONG


def _double(x: int) -> int:
    return 2 * x


def _error(code: str, message: str) -> dict[str, str]:
    return {"code": code, "message": message}


class _ThreadWorker:
    """Both halves the pool sees: a "process" (pid, is_alive, kill, join, exitcode) and its connection."""

    def __init__(self, index: int, dead_at_send: bool, delays: dict[int, float] | None = None) -> None:
        self.pid = 1000 + index
        self.exitcode = None
        self._dead_at_send = dead_at_send  # looks alive to is_alive(), is found dead at send (Ray's race)
        self._delays = delays or {}  # seconds this worker spends on an item, by value (default 0)
        self._gone = threading.Event()
        self._answers: queue.Queue[Any] = queue.Queue()
        self._answers.put(("ready", {"pid": self.pid}))
        self._next: tuple[Any] | None = None  # an answer `poll` took off the queue, for `recv`

    def is_alive(self) -> bool:
        return not self._gone.is_set()

    def kill(self) -> None:
        self._gone.set()

    def join(self, timeout: float | None = None) -> None:
        return None

    def send(self, chunk: Any) -> None:
        if self._dead_at_send and chunk != PING:
            raise EOFError(f"worker {self.pid} is gone")
        if chunk is None:
            self._gone.set()
        elif chunk == PING:
            self._answers.put(PONG)
        else:  # runs the whole chunk, as a transport without `stop_chunk` (a Ray actor) does
            threading.Thread(target=self._run, args=(list(chunk),), daemon=True).start()

    def _run(self, chunk: list[int]) -> None:
        for x in chunk:
            if self._gone.wait(self._delays.get(x, 0.0)):
                return  # killed while on this item
            self._answers.put(_double(x))

    def poll(self, timeout: float | None = None) -> bool:
        if self._next is None:
            try:
                self._next = (self._answers.get(timeout=timeout),)
            except queue.Empty:
                return False
        return True

    def recv(self) -> Any:
        if self._next is None:
            self.poll()
        assert self._next is not None
        (answer,), self._next = self._next, None
        return answer

    def close(self) -> None:
        return None


def _pool(
    dead_at_send: set[int],
    workers: int = 1,
    item_timeout_s: float = 10,
    delays: dict[int, dict[int, float]] | None = None,
) -> tuple[WorkerPool, list[_ThreadWorker]]:
    """A pool on thread workers: the nth worker started is dead at send if n is in `dead_at_send`, and
    spends `delays[n][value]` seconds on an item."""
    started: list[_ThreadWorker] = []
    lock = threading.Lock()

    def launch(index: int, work: Any) -> tuple[_ThreadWorker, _ThreadWorker]:
        with lock:
            n = len(started)
            worker = _ThreadWorker(n, dead_at_send=n in dead_at_send, delays=(delays or {}).get(n))
            started.append(worker)
        return worker, worker

    config = PoolConfig(
        workers=workers, item_timeout_s=item_timeout_s, start_timeout_s=10, queue_limit=1000, chunk_items=4
    )
    pool = WorkerPool(_double, _error, config, launcher=launch)
    pool.start()
    return pool, started


def test_a_worker_found_dead_at_send_fails_no_item_and_is_replaced() -> None:
    pool, started = _pool(dead_at_send={0})
    try:
        results = pool.submit(list(range(20))).result(timeout=30)
    finally:
        pool.close()
    assert results == [2 * x for x in range(20)]
    assert len(started) == 2  # the first worker was replaced once, then served every item
    assert pool.stats().restarts.get("worker_crashed") == 1


def test_a_live_worker_answers_every_item_in_order() -> None:
    pool, started = _pool(dead_at_send=set())
    try:
        results = pool.submit([5, 1, 4, 1, 5, 9, 2, 6]).result(timeout=30)
    finally:
        pool.close()
    assert results == [10, 2, 8, 2, 10, 18, 4, 12] and len(started) == 1


def test_an_item_handed_off_from_a_stuck_worker_is_answered_once() -> None:
    """Worker 0 takes [100, 101], is stuck on 100 past the stuck threshold (half the item timeout), so
    101 goes to worker 1; worker 0 then runs 101 anyway (no `stop_chunk`) and hangs on it until the item
    deadline kills it. 101 was answered by worker 1: the kill must not answer it a second time."""
    hang = 3600.0
    pool, started = _pool(set(), workers=2, item_timeout_s=1.0, delays={0: {100: 0.8, 101: hang}})
    try:
        results = pool.submit([100, 101, 102, 103]).result(timeout=30)
        assert results == [200, 202, 204, 206]
        deadline = time.monotonic() + 30
        while pool.stats().restarts.get("item_timeout", 0) < 1:  # worker 0 killed at its deadline on 101
            assert time.monotonic() < deadline, pool.stats()
            time.sleep(0.05)
        assert results == [200, 202, 204, 206]  # the list the caller holds was not written again
        stats = pool.stats()
        assert (stats.queued, stats.in_flight) == (0, 0), stats  # no item counted twice
        assert pool.submit([1, 2, 3]).result(timeout=30) == [2, 4, 6]
    finally:
        for worker in started:
            worker.kill()
        pool.close()
