"""The pool's fair queue: lanes served in turn, items put back in front of their own lane."""

from __future__ import annotations

from service.pool.fairqueue import FairQueue


def test_lanes_take_turns_and_keep_their_order() -> None:
    queue: FairQueue[int] = FairQueue()
    big, small = object(), object()
    queue.push(big, range(100))
    queue.push(small, [1000])
    assert queue.take(16) == list(range(16))
    assert queue.take(16) == [1000]  # the one-item request is next, not behind 84 more
    assert queue.take(16) == list(range(16, 32)) and len(queue) == 68


def test_put_back_goes_to_the_front_of_its_lane() -> None:
    queue: FairQueue[int] = FairQueue()
    a, b = object(), object()
    queue.push(a, [1, 2, 3])
    queue.push(b, [10, 11])
    chunk = queue.take(2)
    queue.put_back(a, chunk[1:])  # item 1 ran; 2 did not
    assert queue.take(5) == [2, 3] and queue.take(5) == [10, 11] and len(queue) == 0
    queue.put_back(a, [7])  # a lane that had emptied comes back
    assert queue.drain() == [7] and not queue


def test_a_removed_lane_drops_only_its_queued_items() -> None:
    queue: FairQueue[int] = FairQueue()
    gone, stays = object(), object()
    queue.push(gone, range(10))
    queue.push(stays, [100, 101])
    queue.take(4)  # four of `gone` are running: removal cannot take them back
    assert queue.remove_lane(gone) == 6 and len(queue) == 2
    assert queue.remove_lane(gone) == 0
    assert queue.take(5) == [100, 101] and not queue
