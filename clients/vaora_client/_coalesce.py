"""Coalesce concurrent single-item reward calls on one event loop into batched HTTP requests."""

from __future__ import annotations

import asyncio

from .client import AsyncClient
from .errors import ItemError
from .models import RewardBreakdown, RewardItem

DEFAULT_LINGER_S = 0.005  # wait for more items this long after the first (a GRPO step submits all at once)


class RewardCoalescer:
    """Collects `score(item)` awaits and sends them as `reward_batch` calls of up to `max_batch_size` items.

    A batch goes out when full or `linger_s` after its first item. Bound to the running loop of its
    first use, like its `AsyncClient`.

    Args:
        client: The client that sends the batches.
        max_batch_size: Items per batch.
        linger_s: Seconds to wait for more items.
    """

    def __init__(
        self, client: AsyncClient, *, max_batch_size: int, linger_s: float = DEFAULT_LINGER_S
    ) -> None:
        self.client = client
        self.max_batch_size = max_batch_size
        self.linger_s = linger_s
        self._pending: list[tuple[RewardItem, asyncio.Future[RewardBreakdown | ItemError]]] = []
        self._timer: asyncio.TimerHandle | None = None
        self._sending: set[asyncio.Task[None]] = set()

    async def score(self, item: RewardItem) -> RewardBreakdown | ItemError:
        """The item's breakdown or its ItemError; raises the batch's VaoraError when the request failed."""
        loop = asyncio.get_running_loop()
        future: asyncio.Future[RewardBreakdown | ItemError] = loop.create_future()
        self._pending.append((item, future))
        if len(self._pending) >= self.max_batch_size:
            self._flush()
        elif self._timer is None:
            self._timer = loop.call_later(self.linger_s, self._flush)
        return await future

    def _flush(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        batch, self._pending = self._pending, []
        if batch:
            task = asyncio.get_running_loop().create_task(self._send(batch))
            self._sending.add(task)
            task.add_done_callback(self._sending.discard)

    async def _send(
        self, batch: list[tuple[RewardItem, asyncio.Future[RewardBreakdown | ItemError]]]
    ) -> None:
        try:
            results = await self.client.reward_batch([item for item, _ in batch])
        except BaseException as exc:  # every waiter must hear about it, or it hangs
            for _, future in batch:
                if not future.done():
                    future.set_exception(exc)
            if not isinstance(exc, Exception):
                raise
            return
        for (_, future), result in zip(batch, results, strict=True):
            if not future.done():
                future.set_result(result)
