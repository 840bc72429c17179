"""A worker's outcome cache, bounded both in entries and in bytes (least recently used goes first).

An outcome's size is its pickled length times `IN_MEMORY_FACTOR`: measured with tracemalloc on PHYRE
outcomes, the objects in memory take about 1.6x their pickle (plus what scoring later derives from
them); pickling one costs tens of microseconds, against milliseconds for the rollout it saves.
"""

from __future__ import annotations

import pickle
from collections import OrderedDict
from collections.abc import Hashable
from typing import Any

IN_MEMORY_FACTOR = 2


def size_of(value: Any) -> int:
    """Bytes a cached value is counted as."""
    return IN_MEMORY_FACTOR * len(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))


class OutcomeCache:
    """At most `max_items` values and `max_bytes` bytes (by `size_of`); evicts the least recently used."""

    def __init__(self, max_items: int, max_bytes: int) -> None:
        self.max_items, self.max_bytes = max_items, max_bytes
        self._values: OrderedDict[Hashable, tuple[Any, int]] = OrderedDict()
        self.bytes = 0

    def __len__(self) -> int:
        return len(self._values)

    def get(self, key: Hashable) -> Any:
        """The value (now the most recently used), or None."""
        entry = self._values.get(key)
        if entry is None:
            return None
        self._values.move_to_end(key)
        return entry[0]

    def put(self, key: Hashable, value: Any) -> None:
        """Keep a value, evicting the least recently used until both bounds hold (one larger than the
        whole byte bound is not kept)."""
        if self.max_items <= 0 or self.max_bytes <= 0:
            return
        size = size_of(value)
        if size > self.max_bytes:
            return
        old = self._values.pop(key, None)
        if old is not None:
            self.bytes -= old[1]
        self._values[key] = (value, size)
        self.bytes += size
        while len(self._values) > self.max_items or self.bytes > self.max_bytes:
            _, (_, dropped) = self._values.popitem(last=False)
            self.bytes -= dropped
