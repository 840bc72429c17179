"""A progress bar: tqdm when the `progress` extra is installed, else a plain line on stderr."""

from __future__ import annotations

import sys
import time
from typing import TextIO

PLAIN_REFRESH_S = 0.5  # a plain progress line is rewritten at most this often


class Progress:
    """Counts items done out of `total`, starting at `initial` (resumed work).

    Args:
        total: Items in all, when known.
        initial: Items already done before this run.
        label: What is counted.
        enabled: False shows nothing.
        stream: Where the plain bar goes.
    """

    def __init__(
        self,
        total: int | None,
        *,
        initial: int = 0,
        label: str = "items",
        enabled: bool = True,
        stream: TextIO = sys.stderr,
    ) -> None:
        self.total, self.done, self.label, self.enabled, self.stream = total, initial, label, enabled, stream
        self._initial = initial
        self._started = time.monotonic()
        self._shown = 0.0
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                pass
            else:
                self._bar = tqdm(
                    total=total, initial=initial, unit=f" {label}", file=stream, dynamic_ncols=True
                )

    def update(self, n: int) -> None:
        """Count `n` more items."""
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        elif self.enabled and time.monotonic() - self._shown >= PLAIN_REFRESH_S:
            self._show()

    def _show(self) -> None:
        self._shown = time.monotonic()
        rate = (self.done - self._initial) / max(1e-9, self._shown - self._started)
        of = f"/{self.total}" if self.total is not None else ""
        self.stream.write(f"\r{self.done}{of} {self.label} ({rate:.1f}/s)")
        self.stream.flush()

    def close(self) -> None:
        """Finish the bar."""
        if self._bar is not None:
            self._bar.close()
        elif self.enabled:
            self._show()
            self.stream.write("\n")
