"""The worker's outcome cache holds both of its bounds, entries and bytes, evicting the least recently used."""

from __future__ import annotations

import pickle

from service.work.outcome_cache import OutcomeCache, size_of


def test_a_value_is_counted_at_least_at_its_pickled_size() -> None:
    value = {"objects": [{"name": "GREEN BALL", "x": float(i)} for i in range(50)]}
    assert size_of(value) >= len(pickle.dumps(value))


def test_the_byte_bound_holds_and_the_least_recently_used_go_first() -> None:
    one = size_of(b"x" * 10_000)
    cache = OutcomeCache(max_items=1000, max_bytes=5 * one)  # room for five values of this size
    for k in range(5):
        cache.put(k, b"x" * 10_000)
    assert len(cache) == 5 and cache.bytes <= cache.max_bytes
    assert cache.get(0) is not None  # 0 is now the most recently used: 1 goes first
    cache.put(5, b"x" * 10_000)
    assert cache.bytes <= cache.max_bytes and len(cache) == 5
    assert cache.get(1) is None and cache.get(0) is not None and cache.get(5) is not None
    cache.put(6, b"y" * 30_000)  # three slots' worth: three more go
    assert cache.bytes <= cache.max_bytes and cache.get(6) is not None and len(cache) == 3


def test_the_entry_bound_holds_and_nothing_is_kept_past_either_bound() -> None:
    cache = OutcomeCache(max_items=3, max_bytes=10**9)
    for k in range(10):
        cache.put(k, k)
    assert len(cache) == 3 and [cache.get(k) for k in (7, 8, 9)] == [7, 8, 9]
    small = OutcomeCache(max_items=10, max_bytes=100)
    small.put("big", b"z" * 1000)  # larger than the whole bound: not kept
    assert small.get("big") is None and small.bytes == 0
    off = OutcomeCache(max_items=0, max_bytes=10**9)
    off.put("k", 1)
    assert off.get("k") is None
