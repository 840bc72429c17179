"""The pool's default transport: a spawned local process fed over a pipe, with a flag to stop its chunks.

A launcher (`service.pool.slots.Launcher`) returns a worker's (process, connection); this one's process
is multiprocessing's, its connection a `PipeEnd`: the pipe plus a shared integer the worker reads between
items, so the pool can end a running chunk at the next item boundary without a message in the pipe
(whose order the slot thread's reads rely on).
"""

from __future__ import annotations

import os
from multiprocessing.connection import Connection
from typing import Any

from service.pool.worker import worker_main


class PipeEnd:
    """A worker process's end of its pipe and the shared integer that stops its chunks: `stop_chunk(n)`
    makes the worker end its nth chunk at the next item boundary (it answers `Stopped` for the rest)."""

    def __init__(self, conn: Connection, flag: Any) -> None:
        self._conn, self._flag = conn, flag

    def send(self, obj: Any) -> None:
        self._conn.send(obj)

    def poll(self, timeout: float | None = None) -> bool:
        return self._conn.poll(timeout)

    def recv(self) -> Any:
        return self._conn.recv()

    def close(self) -> None:
        self._conn.close()

    def stop_chunk(self, n: int) -> None:
        self._flag.value = max(self._flag.value, n)


def rss_bytes(pid: int) -> int | None:
    """Resident memory of a local process (Linux `/proc/<pid>/statm`), or None when it cannot be read."""
    try:
        with open(f"/proc/{pid}/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return None


def launch_process(ctx: Any, index: int, work: tuple[Any, ...]) -> tuple[Any, PipeEnd]:
    """Start worker `index` in a new process of multiprocessing context `ctx`: (process, its PipeEnd)."""
    parent, child = ctx.Pipe(duplex=True)
    flag = ctx.RawValue("q", 0)  # written by the pool, read by the worker between items
    process = ctx.Process(
        target=worker_main, args=(child, *work, flag), name=f"vaora-worker-{index}", daemon=True
    )
    process.start()
    child.close()
    return process, PipeEnd(parent, flag)
