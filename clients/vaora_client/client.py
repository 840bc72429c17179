"""`Client` and `AsyncClient`: the base class's operations, plus sending, sleeping and closing."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import httpx

from ._base import Answer, Attempts, BaseClient, Call, Op, TimeoutArg
from ._config import USE_CLIENT_DEFAULT
from .errors import ItemError
from .models import (
    DQNResult,
    Outcome,
    OutcomeRewardItem,
    Prompt,
    Readiness,
    RemoteRewards,
    RewardBreakdown,
    RewardItem,
    SimulateItem,
    TaskInfo,
)

T = TypeVar("T")
D = USE_CLIENT_DEFAULT


class Client(BaseClient):
    """A blocking client with one connection pool; thread-safe. Use as a context manager.

    See `BaseClient` for the arguments; `transport` replaces httpx's (tests pass `httpx.MockTransport`).
    Batches bigger than `max_batch_size` go out as concurrent
    requests (threads), at most `max_concurrency` at a time across all threads.
    """

    def __init__(
        self, url: str | None = None, *, transport: httpx.BaseTransport | None = None, **kwargs: Any
    ) -> None:
        super().__init__(url, **kwargs)
        self._http = httpx.Client(limits=self._limits(), headers=self.headers, transport=transport)
        self._gate = threading.BoundedSemaphore(self.max_concurrency)

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection pool."""
        self._http.close()

    def _send(self, call: Call) -> Answer:
        attempts = Attempts()
        while True:
            attempts.count += 1
            request = self._build(self._http, call, attempts)
            try:
                with self._gate:
                    response = self._http.send(request)
            except httpx.TransportError as error:
                delay = self._after(call, attempts, error=error)
            else:
                delay = self._after(call, attempts, response=response)
                if delay is None:
                    return Answer(response, self._context(call, attempts))
                response.close()
            time.sleep(delay)

    def _run(self, op: Op[T]) -> T:
        if len(op.calls) <= 1:  # an empty batch sends nothing
            return op.finish([self._send(call) for call in op.calls])
        with ThreadPoolExecutor(max_workers=min(len(op.calls), self.max_concurrency)) as pool:
            return op.finish(list(pool.map(self._send, op.calls)))

    def simulate(
        self,
        env: str,
        task_id: str,
        action: Sequence[float] | Mapping[str, Any],
        *,
        action_space: str | None = None,
        timeout: TimeoutArg = D,
    ) -> Outcome:
        """Run one action on one task; the outcome (raises ItemError if the service rejects the item)."""
        return self._run(self._op_simulate(SimulateItem(env, task_id, action, action_space), timeout))

    def simulate_batch(
        self, items: Sequence[SimulateItem], *, timeout: TimeoutArg = D
    ) -> list[Outcome | ItemError]:
        """Run many; one Outcome or ItemError per item, in input order."""
        return self._run(self._op_simulate_batch(items, timeout))

    def reward(
        self,
        env: str,
        task_id: str,
        completion: str,
        *,
        expert: str | None = None,
        config: Mapping[str, Any] | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """Score one completion on one task (the service parses, simulates, asks the expert, scores)."""
        return self._run(self._op_reward(RewardItem(env, task_id, completion, expert, config), timeout))

    def reward_outcome(
        self,
        outcome: Mapping[str, Any],
        completion: str,
        *,
        config: Mapping[str, Any] | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """Score one completion against the caller's own outcome, with no simulation."""
        return self._run(self._op_reward(OutcomeRewardItem(outcome, completion, config), timeout))

    def reward_batch(
        self, items: Sequence[RewardItem | OutcomeRewardItem], *, timeout: TimeoutArg = D
    ) -> list[RewardBreakdown | ItemError]:
        """Score many; one RewardBreakdown or ItemError per item, in input order."""
        return self._run(self._op_reward_batch(items, timeout))

    def dqn(
        self,
        env: str,
        task_id: str,
        actions: Sequence[Sequence[float]],
        *,
        action_space: str | None = None,
        top_k: int | None = None,
        timeout: TimeoutArg = D,
    ) -> DQNResult:
        """The expert's success probability per action, and the best `top_k` when asked."""
        return self._run(self._op_dqn(env, task_id, actions, action_space, top_k, timeout))

    def tasks(self, env: str, *, split: str | None = None, timeout: TimeoutArg = D) -> list[str]:
        """Task ids of an environment, optionally of one split."""
        return self._run(self._op_tasks(env, split, timeout))

    def task(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> TaskInfo:
        """One task's objects, goal and description."""
        return self._run(self._op_task(env, task_id, timeout))

    def image(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> bytes:
        """The task's initial scene as PNG bytes."""
        return self._run(self._op_image(env, task_id, timeout))

    def prompt(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> Prompt:
        """The appendix prompt for the task."""
        return self._run(self._op_prompt(env, task_id, timeout))

    def get_reward(
        self,
        query: Sequence[str],
        *,
        prompts: Sequence[str] | None = None,
        labels: Sequence[Any] | None = None,
        timeout: TimeoutArg = D,
    ) -> RemoteRewards:
        """OpenRLHF's remote reward-model call (`/get_reward`), task ids in `labels`."""
        return self._run(self._op_get_reward(query, prompts, labels, timeout))

    def healthz(self, *, timeout: TimeoutArg = D) -> Readiness:
        """Liveness, one attempt."""
        return self._run(self._op_probe("/healthz", timeout))

    def readyz(self, *, timeout: TimeoutArg = D) -> Readiness:
        """Readiness (pool warm, tasks and expert loaded), one attempt."""
        return self._run(self._op_probe("/readyz", timeout))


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
        if len(op.calls) <= 1:  # an empty batch sends nothing
            return op.finish([await self._send(call) for call in op.calls])
        tasks = [asyncio.ensure_future(self._send(call)) for call in op.calls]
        try:
            answers = await asyncio.gather(*tasks)
        except BaseException:  # the first failure wins; the other parts are cancelled, not left running
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            raise
        return op.finish(list(answers))

    async def simulate(
        self,
        env: str,
        task_id: str,
        action: Sequence[float] | Mapping[str, Any],
        *,
        action_space: str | None = None,
        timeout: TimeoutArg = D,
    ) -> Outcome:
        """See `Client.simulate`."""
        return await self._run(self._op_simulate(SimulateItem(env, task_id, action, action_space), timeout))

    async def simulate_batch(
        self, items: Sequence[SimulateItem], *, timeout: TimeoutArg = D
    ) -> list[Outcome | ItemError]:
        """See `Client.simulate_batch`."""
        return await self._run(self._op_simulate_batch(items, timeout))

    async def reward(
        self,
        env: str,
        task_id: str,
        completion: str,
        *,
        expert: str | None = None,
        config: Mapping[str, Any] | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """See `Client.reward`."""
        return await self._run(self._op_reward(RewardItem(env, task_id, completion, expert, config), timeout))

    async def reward_outcome(
        self,
        outcome: Mapping[str, Any],
        completion: str,
        *,
        config: Mapping[str, Any] | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """See `Client.reward_outcome`."""
        return await self._run(self._op_reward(OutcomeRewardItem(outcome, completion, config), timeout))

    async def reward_batch(
        self, items: Sequence[RewardItem | OutcomeRewardItem], *, timeout: TimeoutArg = D
    ) -> list[RewardBreakdown | ItemError]:
        """See `Client.reward_batch`."""
        return await self._run(self._op_reward_batch(items, timeout))

    async def dqn(
        self,
        env: str,
        task_id: str,
        actions: Sequence[Sequence[float]],
        *,
        action_space: str | None = None,
        top_k: int | None = None,
        timeout: TimeoutArg = D,
    ) -> DQNResult:
        """See `Client.dqn`."""
        return await self._run(self._op_dqn(env, task_id, actions, action_space, top_k, timeout))

    async def tasks(self, env: str, *, split: str | None = None, timeout: TimeoutArg = D) -> list[str]:
        """See `Client.tasks`."""
        return await self._run(self._op_tasks(env, split, timeout))

    async def task(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> TaskInfo:
        """See `Client.task`."""
        return await self._run(self._op_task(env, task_id, timeout))

    async def image(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> bytes:
        """See `Client.image`."""
        return await self._run(self._op_image(env, task_id, timeout))

    async def prompt(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> Prompt:
        """See `Client.prompt`."""
        return await self._run(self._op_prompt(env, task_id, timeout))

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
