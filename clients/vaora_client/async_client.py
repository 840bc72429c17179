"""`AsyncClient`: the base class's operations, plus sending, sleeping and closing, over asyncio."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import httpx

from . import _batching, _decode
from ._base import BaseClient
from ._calls import Answer, Attempts, Call, Op, Part, T, TimeoutArg
from ._config import USE_CLIENT_DEFAULT
from .errors import ItemError
from .models import (
    DQNResult,
    Feedback,
    FeedbackItem,
    Outcome,
    OutcomeRewardItem,
    Prompt,
    Readiness,
    RemoteRewards,
    RewardBreakdown,
    RewardItem,
    ServerLimits,
    SimulateItem,
    TaskInfo,
)

D = USE_CLIENT_DEFAULT


class AsyncClient(BaseClient):
    """The asyncio twin of `Client`, with the same methods as coroutines. Use as an async context manager.

    The concurrency cap is an `asyncio.Semaphore` of `max_concurrency`; bind one client to one event loop.
    """

    def __init__(
        self, url: str | None = None, *, transport: httpx.AsyncBaseTransport | None = None, **kwargs: Any
    ) -> None:
        super().__init__(url, **kwargs)
        self._http = httpx.AsyncClient(limits=self._limits(), headers=self.headers, transport=transport)
        self._gate: asyncio.Semaphore | None = None

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        """Close the connection pool."""
        await self._http.aclose()

    async def _send(self, call: Call) -> Answer:
        if self._gate is None:
            self._gate = asyncio.Semaphore(self.max_concurrency)
        attempts = Attempts()
        while True:
            attempts.count += 1
            request = self._build(self._http, call, attempts)
            try:
                async with self._gate:
                    response = await self._http.send(request)
            except httpx.TransportError as error:
                delay = self._after(call, attempts, error=error)
            else:
                delay = self._after(call, attempts, response=response)
                if delay is None:
                    return Answer(response, self._context(call, attempts))
                await response.aclose()
            await asyncio.sleep(delay)

    async def _run(self, op: Op[T]) -> T:
        return op.finish([await self._send(call) for call in op.calls])

    async def limits(self, *, timeout: TimeoutArg = D) -> ServerLimits:
        """See `Client.limits`."""
        if self.server_limits is None:
            self.server_limits = self._limits_from(await self._send(self._limits_call(timeout)))
        return self.server_limits

    async def _batch(
        self, path: str, items: Sequence[Any], decode: Callable[[Mapping[str, Any]], T], timeout: TimeoutArg
    ) -> list[T | ItemError]:
        if not items:
            return []
        plan = self._plan(path, items, await self.limits(), timeout)

        async def run(part: Part) -> tuple[Sequence[int], list[T | ItemError]]:
            results = self._part_results(part, await self._send(part.call), decode)
            if results is not None:
                return part.indices, results
            return _batching.joined(await asyncio.gather(*(run(half) for half in self._halves(plan, part))))

        tasks = [asyncio.ensure_future(run(part)) for part in plan.parts]
        try:
            return _batching.assemble(plan.size, plan.refused, await asyncio.gather(*tasks))
        except BaseException:  # the first failure wins; the other parts are cancelled, not left running
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            raise

    async def simulate(
        self,
        env: str,
        task_id: str,
        action: Sequence[float] | Mapping[str, Any],
        *,
        action_space: str,
        tool: str | None = None,
        timeout: TimeoutArg = D,
    ) -> Outcome:
        """See `Client.simulate`."""
        return await self._run(
            self._op_simulate(SimulateItem(env, task_id, action, action_space, tool), timeout)
        )

    async def simulate_batch(
        self, items: Sequence[SimulateItem], *, timeout: TimeoutArg = D
    ) -> list[Outcome | ItemError]:
        """See `Client.simulate_batch`."""
        return await self._batch("/simulate", items, _decode.outcome, timeout)

    async def reward(
        self,
        env: str,
        task_id: str,
        completion: str,
        *,
        expert: str | None = None,
        config: Mapping[str, Any] | None = None,
        expert_split: str | None = None,
        reward: str | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """See `Client.reward`."""
        item = RewardItem(env, task_id, completion, expert, config, expert_split, reward)
        return await self._run(self._op_reward(item, timeout))

    async def reward_outcome(
        self,
        outcome: Mapping[str, Any],
        completion: str,
        *,
        config: Mapping[str, Any] | None = None,
        reward: str | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """See `Client.reward_outcome`."""
        item = OutcomeRewardItem(outcome, completion, config, reward)
        return await self._run(self._op_reward(item, timeout))

    async def reward_batch(
        self, items: Sequence[RewardItem | OutcomeRewardItem], *, timeout: TimeoutArg = D
    ) -> list[RewardBreakdown | ItemError]:
        """See `Client.reward_batch`."""
        return await self._batch("/reward", items, _decode.breakdown, timeout)

    async def feedback(
        self,
        env: str,
        task_id: str,
        attempts: Sequence[Mapping[str, Any]],
        *,
        expert: str | None = None,
        expert_split: str | None = None,
        reward: str | None = None,
        discount: float | None = None,
        frames: bool = True,
        timeout: TimeoutArg = D,
    ) -> Feedback:
        """Multi-turn: what the latest of `attempts` did (text, key frames), its reward and the episode's.

        Stateless: send the whole episode each turn (docs/feedback.md).
        """
        item = FeedbackItem(env, task_id, attempts, expert, expert_split, reward, discount, frames)
        return await self._run(self._op_feedback(item, timeout))

    async def feedback_batch(
        self, items: Sequence[FeedbackItem], *, timeout: TimeoutArg = D
    ) -> list[Feedback | ItemError]:
        """See `Client.feedback_batch`."""
        return await self._batch("/feedback", items, _decode.feedback, timeout)

    async def dqn(
        self,
        env: str,
        task_id: str,
        actions: Sequence[Sequence[float]],
        *,
        action_space: str,
        top_k: int | None = None,
        timeout: TimeoutArg = D,
    ) -> DQNResult:
        """See `Client.dqn`."""
        return await self._run(self._op_dqn(env, task_id, actions, action_space, top_k, timeout))

    async def tasks(self, env: str, *, split: str | None = None, timeout: TimeoutArg = D) -> list[str]:
        """See `Client.tasks`."""
        return await self._run(self._op_tasks(env, split, timeout))

    async def splits(self, env: str, *, timeout: TimeoutArg = D) -> list[str]:
        """See `Client.splits`."""
        return await self._run(self._op_splits(env, timeout))

    async def task(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> TaskInfo:
        """See `Client.task`."""
        return await self._run(self._op_task(env, task_id, timeout))

    async def image(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> bytes:
        """See `Client.image`."""
        return await self._run(self._op_image(env, task_id, timeout))

    async def prompt(self, env: str, task_id: str, *, tool: str | None = None, timeout: TimeoutArg = D) -> Prompt:
        """See `Client.prompt`."""
        return await self._run(self._op_prompt(env, task_id, timeout, tool))

    async def get_reward(
        self,
        query: Sequence[str],
        *,
        prompts: Sequence[str] | None = None,
        labels: Sequence[Any] | None = None,
        timeout: TimeoutArg = D,
    ) -> RemoteRewards:
        """See `Client.get_reward`."""
        return await self._run(self._op_get_reward(query, prompts, labels, timeout))

    async def healthz(self, *, timeout: TimeoutArg = D) -> Readiness:
        """See `Client.healthz`."""
        return await self._run(self._op_probe("/healthz", timeout))

    async def readyz(self, *, timeout: TimeoutArg = D) -> Readiness:
        """See `Client.readyz`."""
        return await self._run(self._op_probe("/readyz", timeout))
