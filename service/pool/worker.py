"""The worker side of `service.pool.pool`: preload once, then answer each chunk one result per item.

`preload` and `answers` are the transport-free part, shared by the pipe-fed process (`worker_main`)
and the Ray actor (`service.pool.ray_pool`).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from multiprocessing.connection import Connection
from typing import Any

INTERNAL = "internal"  # error code of an item whose function raised (a bug) or whose result could not be sent
PING, PONG = "ping", "pong"  # an idle worker's liveness check: the pool sends PING, the worker answers PONG


class Stopped:
    """What a worker answers in place of a chunk's remaining items once the pool stopped the chunk (its
    caller left, or its unstarted items went to another worker): the chunk ends there."""


STOPPED = Stopped()


def worker_main(
    conn: Connection,
    fn: Callable[[Any], Any],
    error_value: Callable[[str, str], Any],
    initializer: Callable[..., dict[str, Any] | None] | None,
    initargs: tuple[Any, ...],
    prepare: Callable[[list[Any]], None] | None = None,
    stop_flag: Any = None,
) -> None:
    """A worker process: preload, say ready (or why not), then answer each chunk one result per item.

    Args:
        conn: this worker's end of its pipe to the pool.
        fn: the per-item function; it returns errors as values.
        error_value: builds the error value of an item `fn` raised on.
        initializer: preloads the process; its dict is reported with the ready signal.
        initargs: arguments of `initializer`.
        prepare: called with each chunk before its items (batching across them); failures are ignored.
        stop_flag: a shared integer the pool sets to n to stop its nth chunk (counting from 1) at the next
            item boundary; the worker then answers STOPPED for the rest of it.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the parent drains us
    kind, info = preload(initializer, initargs)
    conn.send((kind, info))
    if kind != "ready":  # reported; the slot retries with a back-off
        return
    chunks = 0
    while True:
        try:
            chunk = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if chunk is None:
            return
        if chunk == PING:
            conn.send(PONG)
            continue
        chunks += 1
        stop = None if stop_flag is None else (lambda n=chunks: stop_flag.value >= n)
        for result in answers(chunk, fn, error_value, prepare, stop):
            try:
                conn.send(result)
            except (EOFError, OSError):
                return
            except Exception as exc:  # the result does not pickle
                conn.send(error_value(INTERNAL, f"result cannot be sent: {type(exc).__name__}: {exc}"))


def preload(
    initializer: Callable[..., dict[str, Any] | None] | None, initargs: tuple[Any, ...]
) -> tuple[str, Any]:
    """Run the initializer: ("ready", {"pid": ..., **what it returned}) or ("failed", why)."""
    try:
        info = (initializer(*initargs) if initializer is not None else None) or {}
    except BaseException as exc:
        return "failed", f"{type(exc).__name__}: {exc}"
    return "ready", {"pid": os.getpid(), **info}


def answers(
    chunk: list[Any],
    fn: Callable[[Any], Any],
    error_value: Callable[[str, str], Any],
    prepare: Callable[[list[Any]], None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> Iterator[Any]:
    """One result per item of a chunk, in order: `prepare` first, then `fn` on each (errors as values).

    `stop()` is asked before each item; once it is true the chunk ends with one STOPPED answer.
    """
    if prepare is not None:
        try:
            prepare(chunk)
        except Exception:  # an optimisation only: the items still run one by one
            pass
    for payload in chunk:
        if stop is not None and stop():
            yield STOPPED
            return
        try:
            yield fn(payload)
        except Exception as exc:  # a bug in fn: still one answer for the item
            yield error_value(INTERNAL, f"{type(exc).__name__}: {exc}")
