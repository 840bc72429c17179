"""uvicorn's HTTP protocol with a deadline and a byte bound on request headers, and JSON parse errors.

uvicorn times out idle keep-alive connections but not a request whose headers trickle in (slowloris),
and its httptools parser buffers a header of any size; the ASGI app only sees a request once its
headers are complete, so these guards live in the protocol. Bodies are timed and sized in the app
(`service.http.middleware.EdgeMiddleware`).
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from service.errors import ItemError, item_error

REASONS = {400: b"Bad Request", 431: b"Request Header Fields Too Large"}


class HeaderDeadlineProtocol(HttpToolsProtocol):
    """Closes a connection whose request headers have not all arrived `header_timeout_s` after it began;
    answers 431 and closes one whose request line and headers pass `max_header_bytes`."""

    header_timeout_s: float = 10.0
    max_header_bytes: int = 64 * 1024
    _header_timer: asyncio.TimerHandle | None = None
    _in_headers: bool = True  # bytes now arriving belong to a request line or headers
    _header_bytes: int = 0
    _tail: bytes = b""  # the last bytes of the previous chunk, to find a `\r\n\r\n` that spans two

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        """Arm the deadline for the first request's headers."""
        super().connection_made(transport)
        self._arm()

    def data_received(self, data: bytes) -> None:
        """Count header bytes before the parser buffers them; past the bound, 431 and close."""
        if self._in_headers and not self.transport.is_closing():
            room = self.max_header_bytes - self._header_bytes
            if len(data) > room and b"\r\n\r\n" not in self._tail + data[: max(room, 0) + 4]:
                self._refuse(431, item_error("header_too_large", "headers", f"headers: more than "
                             f"{self.max_header_bytes} bytes; limit VAORA_MAX_HEADER_BYTES"))
                return
            self._header_bytes += len(data)
            self._tail = data[-3:]
        super().data_received(data)

    def send_400_response(self, msg: str) -> None:
        """A request the parser cannot read gets the documented JSON error, not uvicorn's plain text."""
        self._refuse(400, item_error("invalid_http", "request", "request: not a valid HTTP/1.1 request"))

    def _refuse(self, status: int, error: ItemError) -> None:
        body = json.dumps({"error": error.to_dict()}).encode()
        self.transport.write(b"HTTP/1.1 %d %s\r\ncontent-type: application/json\r\ncontent-length: %d\r\n"
                             b"connection: close\r\n\r\n%s" % (status, REASONS[status], len(body), body))
        self.transport.close()

    def on_message_complete(self) -> None:
        """The next bytes on this connection start the next request's headers."""
        super().on_message_complete()
        self._in_headers, self._header_bytes, self._tail = True, 0, b""

    def on_message_begin(self) -> None:
        """A request began: its headers are due within the deadline."""
        super().on_message_begin()
        if self._header_timer is None:
            self._arm()

    def on_headers_complete(self) -> None:
        """The headers are in: the body's own deadline and size limit take over."""
        self._disarm()
        self._in_headers = False
        super().on_headers_complete()

    def on_response_complete(self) -> None:
        """Between requests uvicorn's keep-alive timeout applies."""
        self._disarm()
        super().on_response_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        """No timer outlives its connection."""
        self._disarm()
        super().connection_lost(exc)

    def _arm(self) -> None:
        self._disarm()
        self._header_timer = self.loop.call_later(self.header_timeout_s, self._expired)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _expired(self) -> None:
        self._header_timer = None
        if not self.transport.is_closing():
            self.transport.close()


def protocol_with_deadline(header_timeout_s: float, max_header_bytes: int = 64 * 1024) -> Any:
    """A HeaderDeadlineProtocol class with its deadline and header bound set (uvicorn takes a class)."""
    return type("HeaderDeadline", (HeaderDeadlineProtocol,),
                {"header_timeout_s": header_timeout_s, "max_header_bytes": max_header_bytes})
