"""How long a refused request should wait: the queue's measured drain rate, not a guess per item.

The pool notes when each item is answered; the rate is the answers of the last `window_s` seconds over
the time they span. A request refused because the queue is full fits once `excess` items (what it
lacks) have drained, so Retry-After is `excess / rate`, rounded up, at least 1 s and at most a cap.
"""

from __future__ import annotations

import math
from collections import deque

RETRY_AFTER_MAX_S = 60  # cap of the estimate: past it a client should rather back off on its own
DRAIN_WINDOW_S = 10.0  # answers older than this do not count (the rate follows the current load)
DRAIN_SAMPLES = 1024  # answers remembered at most (at high rates the window is shorter)


class DrainRate:
    """Items per second the pool answered recently. Not thread-safe: the pool holds its lock."""

    def __init__(self, window_s: float = DRAIN_WINDOW_S, samples: int = DRAIN_SAMPLES) -> None:
        self._window_s = window_s
        self._times: deque[float] = deque(maxlen=samples)

    def record(self, now: float) -> None:
        """One item was answered at `now` (monotonic seconds)."""
        self._times.append(now)

    def per_second(self, now: float) -> float | None:
        """The recent rate, or None with fewer than two answers in the window (nothing measured yet)."""
        while self._times and self._times[0] < now - self._window_s:
            self._times.popleft()
        if len(self._times) < 2 or self._times[-1] <= self._times[0]:
            return None
        return (len(self._times) - 1) / (self._times[-1] - self._times[0])


def retry_after(excess: int, rate: float | None, fallback_rate: float) -> int:
    """Whole seconds until `excess` more items have drained at `rate` (or `fallback_rate` when None)."""
    per_second = rate if rate is not None else fallback_rate
    wait = excess / per_second if per_second > 0 else RETRY_AFTER_MAX_S
    return int(min(RETRY_AFTER_MAX_S, max(1, math.ceil(wait))))
