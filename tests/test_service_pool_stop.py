"""A chunk a worker holds can be taken back at an item boundary: when its caller leaves (the items it
has not started never run) and when the worker is stuck (they run on another worker, each once); a
worker grown past its memory bound is replaced between chunks, losing nothing.

Real worker processes; each item leaves a file naming the process that started it, and an item can be
held at a gate (a file the test never or later creates), so what ran where is read, not timed.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from service.pool.pool import WorkerPool
from service.pool.state import PoolConfig

GATE_WAIT_S = 30  # a gated item gives up after this (the tests release or kill it well before)


def _run(payload: tuple[str, int, bool]) -> int:
    """Note the start (`started-<x>-<pid>`), wait at the gate if asked, answer 2x."""
    folder, x, gated = payload
    Path(folder, f"started-{x}-{os.getpid()}").touch()
    end = time.monotonic() + GATE_WAIT_S
    while gated and not Path(folder, "release").exists() and time.monotonic() < end:
        time.sleep(0.01)
    return 2 * x


_HELD: list[bytes] = []


def _hog(mb: int) -> int:
    """Keep `mb` MB more (written, so resident) and answer this worker's pid."""
    _HELD.append(b"x" * (mb << 20))
    return os.getpid()


def _error(code: str, message: str) -> dict[str, str]:
    return {"code": code, "message": message}


def _pool(workers: int, chunk_items: int, item_timeout_s: float, fn: Callable[[Any], Any] = _run,
          max_rss_mb: int = 0) -> WorkerPool:
    config = PoolConfig(workers=workers, item_timeout_s=item_timeout_s, start_timeout_s=60,
                        queue_limit=1000, chunk_items=chunk_items, max_rss_bytes=max_rss_mb << 20)
    pool = WorkerPool(fn, _error, config)
    pool.start()
    _until(lambda: pool.stats().ready, 60, "workers never became ready")
    return pool


def _until(condition: Callable[[], Any], seconds: float, why: str) -> Any:
    end = time.monotonic() + seconds
    while not (value := condition()):
        assert time.monotonic() < end, why
        time.sleep(0.02)
    return value


def _starts(folder: Path) -> dict[int, list[int]]:
    """item -> the PIDs that started it."""
    runs: dict[int, list[int]] = {}
    for path in folder.glob("started-*"):
        _, x, pid = path.name.split("-")
        runs.setdefault(int(x), []).append(int(pid))
    return runs


def test_a_cancelled_chunk_stops_after_the_item_it_is_on(tmp_path: Path) -> None:
    pool = _pool(workers=1, chunk_items=16, item_timeout_s=60)
    try:
        pid = pool.stats().workers[0].pid
        future = pool.submit([(str(tmp_path), x, x == 1) for x in range(8)])  # one chunk of 8
        _until(lambda: 1 in _starts(tmp_path), 30, "item 1 never started")
        pool.cancel(future)
        (tmp_path / "release").touch()
        _until(lambda: (s := pool.stats()).in_flight == 0 and s.queued == 0 and not s.workers[0].busy,
               30, "the cancelled chunk never ended")
        assert sorted(_starts(tmp_path)) == [0, 1]  # items 2..7 never ran
        # the same worker serves the next batch, its answers in step with the pool's reads
        assert pool.submit([(str(tmp_path), x, False) for x in (5, 6)]).result(timeout=30) == [10, 12]
        stats = pool.stats()
        assert stats.workers[0].pid == pid and sum(stats.restarts.values()) == 0
    finally:
        pool.close()


def test_a_stopped_workers_unstarted_items_run_on_another_worker_once(tmp_path: Path) -> None:
    # item deadline 4 s: stuck after 2 s; the held chunk is items 0..7, the other worker's 8..15
    pool = _pool(workers=2, chunk_items=8, item_timeout_s=4)
    try:
        future = pool.submit([(str(tmp_path), x, x in (1, 9)) for x in range(16)])
        _until(lambda: {1, 9} <= set(_starts(tmp_path)), 30, "the gated items never started")
        stopped = _starts(tmp_path)[1][0]
        os.kill(stopped, signal.SIGSTOP)
        (tmp_path / "release").touch()  # the other worker goes on; the stopped one cannot
        # items 2..7, which the stopped worker held but had not started, run elsewhere before its
        # deadline replaces it
        everything_else = set(range(16)) - {1}
        runs = _until(lambda: (r := _starts(tmp_path)).keys() >= everything_else and r,
                      30, "the stopped worker's items waited behind it")
        assert pool.stats().restarts["item_timeout"] == 0
        assert all(runs[x] != [stopped] for x in range(2, 8))
        results = future.result(timeout=30)
    finally:
        pool.close()
    assert results[1]["code"] == "item_timeout"
    assert [r for i, r in enumerate(results) if i != 1] == [2 * x for x in range(16) if x != 1]
    assert {x: len(pids) for x, pids in _starts(tmp_path).items()} == {x: 1 for x in range(16)}
    stats = pool.stats()
    assert stats.items_done == 16 and stats.in_flight == 0


def test_a_worker_past_its_memory_bound_is_replaced_between_chunks(tmp_path: Path) -> None:
    # each item keeps 60 MB: a worker passes 250 MB within a few one-item chunks and is replaced
    pool = _pool(workers=1, chunk_items=1, item_timeout_s=60, fn=_hog, max_rss_mb=250)
    try:
        pids = pool.submit([60] * 12).result(timeout=120)
        stats = pool.stats()
    finally:
        pool.close()
    assert all(isinstance(pid, int) for pid in pids)  # every item answered, none failed
    assert len(set(pids)) >= 2 and stats.restarts["max_rss"] >= 1
    assert sum(v for k, v in stats.restarts.items() if k != "max_rss") == 0  # no fault, no crash
    # no worker ran more than the items that fit under the bound plus the one that passed it
    assert max(pids.count(pid) for pid in set(pids)) <= 250 // 60 + 1
