"""The pool's launcher seam (`service.pool.slots.Launcher`) with a transport whose workers are threads.

The contract says a connection raises EOFError *or* OSError once its worker is gone, at any call. A
pipe to a dead process raises OSError at `send`; a Ray actor that died while idle can look alive to
the slot's idle check and raise EOFError only at `send`. Either way nothing of the chunk ran, so no
item may fail: the chunk goes back to the queue and a new worker takes the slot.
"""

from __future__ import annotations

import queue
import threading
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

    def __init__(self, index: int, dead_at_send: bool) -> None:
        self.pid = 1000 + index
        self.exitcode = None
        self._dead_at_send = dead_at_send  # looks alive to is_alive(), is found dead at send (Ray's race)
        self._killed = False
        self._answers: queue.Queue[Any] = queue.Queue()
        self._answers.put(("ready", {"pid": self.pid}))
        self._next: tuple[Any] | None = None  # an answer `poll` took off the queue, for `recv`

    def is_alive(self) -> bool:
        return not self._killed

    def kill(self) -> None:
        self._killed = True

    def join(self, timeout: float | None = None) -> None:
        return None

    def send(self, chunk: Any) -> None:
        if self._dead_at_send and chunk != PING:
            raise EOFError(f"worker {self.pid} is gone")
        if chunk is None:
            self._killed = True
        elif chunk == PING:
            self._answers.put(PONG)
        else:
            for x in chunk:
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


def _pool(dead_at_send: set[int]) -> tuple[WorkerPool, list[_ThreadWorker]]:
    started: list[_ThreadWorker] = []
    lock = threading.Lock()

    def launch(index: int, work: Any) -> tuple[_ThreadWorker, _ThreadWorker]:
        with lock:
            worker = _ThreadWorker(len(started), dead_at_send=len(started) in dead_at_send)
            started.append(worker)
        return worker, worker

    config = PoolConfig(workers=1, item_timeout_s=10, start_timeout_s=10, queue_limit=1000, chunk_items=4)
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
