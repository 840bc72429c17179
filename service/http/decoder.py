"""Large bodies are decoded and validated in helper processes, so the event loop keeps answering.

`json.loads` and pydantic hold the GIL for their whole run (a 15 MB body: about a second), so a thread
would not help; a process does. Small bodies (most requests) are read inline: a round trip to a
helper costs more than they do. Each helper is a daemon process on its own pipe; it exits when the
server goes away (its pipe closes), even when the server was killed.
"""

from __future__ import annotations

import asyncio
import multiprocessing
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import Any

from service.errors import ItemError, item_error
from service.http.edge import decode
from service.http.edge.types import Decoded
from service.http.limits import Limits

# Below this a body decodes in a few milliseconds (~5 ms at 256 KB): inline is cheaper than a round trip.
INLINE_BODY_BYTES = 256 * 1024
SLICE_ENTRIES = 256  # decoded items per message from a helper (see `_messages`)


def _serve(conn: Connection) -> None:
    """A helper process: decode each (kind, raw, limits) it is sent, until its pipe closes."""
    import service.vaora  # noqa: F401  (imported once, before the first body)

    while True:
        try:
            kind, raw, limits = conn.recv()
        except (EOFError, OSError):
            return
        try:
            result: Any = decode(kind, raw, limits)
        except Exception as exc:  # a bug in decoding: that request's error, the helper lives on
            result = item_error("internal", "body", f"decoding failed: {type(exc).__name__}")
        try:
            for message in _messages(result):
                conn.send(message)
        except (EOFError, OSError):
            return


def _messages(result: Decoded | ItemError) -> list[Any]:
    """What the helper sends for one body: an error, or the Decoded without its entries, then the entries
    in slices. Unpickling one message holds the GIL for all of it (4,096 jobs: tens of ms), so the
    server's reading thread takes them a slice at a time and the event loop runs in between."""
    if isinstance(result, ItemError):
        return [result]
    entries = result.entries
    slices = [entries[i : i + SLICE_ENTRIES] for i in range(0, len(entries), SLICE_ENTRIES)]
    return [(replace(result, entries=()), len(slices)), *slices]


class Decoder:
    """Decodes request bodies: inline when small, in `processes` helper processes when large."""

    def __init__(self, limits: Limits, processes: int = 1) -> None:
        self.limits = limits
        self.processes = processes
        self._ctx = multiprocessing.get_context("spawn")
        self._free: asyncio.Queue[tuple[Any, Connection]] | None = None
        self._helpers: list[tuple[Any, Connection]] = []

    def start(self) -> None:
        """Start the helper processes (spawned: nothing of the server's state is copied). Call in the loop."""
        self._free = asyncio.Queue()
        for _ in range(self.processes):
            self._free.put_nowait(self._spawn())

    async def decode(self, kind: str, raw: bytes) -> Decoded | ItemError:
        """The request's jobs, or the request-level error."""
        if len(raw) <= INLINE_BODY_BYTES or self._free is None or not self.processes:
            return decode(kind, raw, self.limits)
        helper = await self._free.get()
        trip = asyncio.get_running_loop().run_in_executor(None, self._round_trip, helper[1], kind, raw)
        trip.add_done_callback(lambda done: self._release(helper, done))  # also if the caller goes away
        try:
            return await asyncio.shield(trip)
        except (EOFError, OSError):  # the helper died (killed, out of memory): decode this one here
            return await asyncio.to_thread(decode, kind, raw, self.limits)

    def _release(self, helper: tuple[Any, Connection], done: asyncio.Future) -> None:
        """Give the helper back once its round trip is over; a dead one is replaced."""
        assert self._free is not None
        if not done.cancelled() and done.exception() is not None:
            self._stop(helper)
            helper = self._spawn()
        self._free.put_nowait(helper)

    def close(self) -> None:
        """Stop the helper processes."""
        for helper in list(self._helpers):
            self._stop(helper)

    def _round_trip(self, conn: Connection, kind: str, raw: bytes) -> Decoded | ItemError:
        conn.send((kind, raw, self.limits))
        first = conn.recv()
        if isinstance(first, ItemError):
            return first
        shell, count = first
        entries: list[Any] = []
        for _ in range(count):
            entries.extend(conn.recv())
        return replace(shell, entries=tuple(entries))

    def _spawn(self) -> tuple[Any, Connection]:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(target=_serve, args=(child,), name="vaora-decoder", daemon=True)
        process.start()
        child.close()
        self._helpers.append((process, parent))
        return process, parent

    def _stop(self, helper: tuple[Any, Connection]) -> None:
        process, conn = helper
        if helper in self._helpers:
            self._helpers.remove(helper)
        conn.close()
        process.join(1.0)
        if process.is_alive():
            process.kill()
            process.join(1.0)
