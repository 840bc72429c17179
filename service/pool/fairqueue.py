"""The pool's queue: one lane per request, served round-robin, so a large batch cannot starve a small one."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from typing import Generic, TypeVar

T = TypeVar("T")


class FairQueue(Generic[T]):
    """Items grouped in lanes (one per submitted batch); `take` serves the lanes in turn.

    A chunk comes from one lane (so a batch's items that share a task stay together); the lane then
    goes to the back of the rotation. Not thread-safe: the pool holds its lock around every call.
    """

    def __init__(self) -> None:
        self._lanes: deque[tuple[object, deque[T]]] = deque()
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def push(self, lane: object, items: Iterable[T]) -> None:
        """Queue a batch's items as a new lane at the back of the rotation."""
        queue = deque(items)
        if queue:
            self._lanes.append((lane, queue))
            self._size += len(queue)

    def take(self, n: int) -> list[T]:
        """Up to `n` items from the lane whose turn it is."""
        if not self._lanes:
            return []
        lane, queue = self._lanes.popleft()
        chunk = [queue.popleft() for _ in range(min(n, len(queue)))]
        if queue:
            self._lanes.append((lane, queue))
        self._size -= len(chunk)
        return chunk

    def put_back(self, lane: object, items: list[T]) -> None:
        """Return items (taken from `lane`, not run) to the front of their lane, and the lane to the front."""
        if not items:
            return
        for i, (name, queue) in enumerate(self._lanes):
            if name is lane:
                queue.extendleft(reversed(items))
                del self._lanes[i]
                self._lanes.appendleft((name, queue))
                break
        else:
            self._lanes.appendleft((lane, deque(items)))
        self._size += len(items)

    def remove_lane(self, lane: object) -> int:
        """Drop a lane and its queued items (its caller left); how many were dropped."""
        for i, (name, queue) in enumerate(self._lanes):
            if name is lane:
                del self._lanes[i]
                self._size -= len(queue)
                return len(queue)
        return 0

    def drain(self) -> list[T]:
        """Remove and return every item."""
        items = [item for _, queue in self._lanes for item in queue]
        self._lanes.clear()
        self._size = 0
        return items
