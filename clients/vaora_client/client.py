"""`Client`: the base class's operations, plus sending, sleeping and closing (its twin: `async_client`)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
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


class Client(BaseClient):
    """A blocking client with one connection pool; thread-safe. Use as a context manager.

    See `BaseClient` for the arguments; `transport` replaces httpx's (tests pass `httpx.MockTransport`).
    Batches are cut under `max_batch_size` and the server's advertised limits and go out as concurrent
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
        return op.finish([self._send(call) for call in op.calls])

    def limits(self, *, timeout: TimeoutArg = D) -> ServerLimits:
        """The server's request limits (`GET /limits`), read once; built-in defaults when it has none."""
        if self.server_limits is None:
            self.server_limits = self._limits_from(self._send(self._limits_call(timeout)))
        return self.server_limits

    def _batch(
        self, path: str, items: Sequence[Any], decode: Callable[[Mapping[str, Any]], T], timeout: TimeoutArg
    ) -> list[T | ItemError]:
        if not items:
            return []
        plan = self._plan(path, items, self.limits(), timeout)

        def run(part: Part) -> tuple[Sequence[int], list[T | ItemError]]:
            results = self._part_results(part, self._send(part.call), decode)
            if results is not None:
                return part.indices, results
            return _batching.joined([run(half) for half in self._halves(plan, part)])

        if len(plan.parts) <= 1:
            return _batching.assemble(plan.size, plan.refused, [run(part) for part in plan.parts])
        with ThreadPoolExecutor(max_workers=min(len(plan.parts), self.max_concurrency)) as pool:
            return _batching.assemble(plan.size, plan.refused, list(pool.map(run, plan.parts)))

    def simulate(
        self,
        env: str,
        task_id: str,
        action: Sequence[float] | Mapping[str, Any],
        *,
        action_space: str,
        tool: str | None = None,
        timeout: TimeoutArg = D,
    ) -> Outcome:
        """Run one action on one task; the outcome (raises ItemError if the service rejects the item).

        `action_space` is required: PHYRE `normalized` or `pixel`, Virtual Tools `world` or `pixel`.
        """
        return self._run(self._op_simulate(SimulateItem(env, task_id, action, action_space, tool), timeout))

    def simulate_batch(
        self, items: Sequence[SimulateItem], *, timeout: TimeoutArg = D
    ) -> list[Outcome | ItemError]:
        """Run many; one Outcome or ItemError per item, in input order."""
        return self._batch("/simulate", items, _decode.outcome, timeout)

    def reward(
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
        """Score one completion on one task (the service parses, simulates, asks the expert, scores).

        `reward` picks the preset (`REWARD_PRESETS`: `vaora`, its ablations, `eg`, `binary`).
        """
        item = RewardItem(env, task_id, completion, expert, config, expert_split, reward)
        return self._run(self._op_reward(item, timeout))

    def reward_outcome(
        self,
        outcome: Mapping[str, Any],
        completion: str,
        *,
        config: Mapping[str, Any] | None = None,
        reward: str | None = None,
        timeout: TimeoutArg = D,
    ) -> RewardBreakdown:
        """Score one completion against the caller's own outcome, with no simulation."""
        return self._run(self._op_reward(OutcomeRewardItem(outcome, completion, config, reward), timeout))

    def reward_batch(
        self, items: Sequence[RewardItem | OutcomeRewardItem], *, timeout: TimeoutArg = D
    ) -> list[RewardBreakdown | ItemError]:
        """Score many; one RewardBreakdown or ItemError per item, in input order."""
        return self._batch("/reward", items, _decode.breakdown, timeout)

    def feedback(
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
        return self._run(self._op_feedback(item, timeout))

    def feedback_batch(self, items: Sequence[FeedbackItem], *, timeout: TimeoutArg = D) -> list[Feedback | ItemError]:
        """Many episodes' latest attempts; one Feedback or ItemError per item, in input order."""
        return self._batch("/feedback", items, _decode.feedback, timeout)

    def dqn(
        self,
        env: str,
        task_id: str,
        actions: Sequence[Sequence[float]],
        *,
        action_space: str,
        top_k: int | None = None,
        timeout: TimeoutArg = D,
    ) -> DQNResult:
        """The expert's success probability per action, and the best `top_k` when asked.

        `action_space` is required (`normalized` or `pixel` on PHYRE), as for `simulate`.
        """
        return self._run(self._op_dqn(env, task_id, actions, action_space, top_k, timeout))

    def tasks(self, env: str, *, split: str | None = None, timeout: TimeoutArg = D) -> list[str]:
        """Task ids of an environment, optionally of one split."""
        return self._run(self._op_tasks(env, split, timeout))

    def splits(self, env: str, *, timeout: TimeoutArg = D) -> list[str]:
        """The split names `tasks(env, split=...)` takes."""
        return self._run(self._op_splits(env, timeout))

    def task(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> TaskInfo:
        """One task's objects, goal and description."""
        return self._run(self._op_task(env, task_id, timeout))

    def image(self, env: str, task_id: str, *, timeout: TimeoutArg = D) -> bytes:
        """The task's initial scene as PNG bytes."""
        return self._run(self._op_image(env, task_id, timeout))

    def prompt(self, env: str, task_id: str, *, tool: str | None = None, timeout: TimeoutArg = D) -> Prompt:
        """The appendix prompt for the task (Virtual Tools: describing `tool`, default the task's first)."""
        return self._run(self._op_prompt(env, task_id, timeout, tool))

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


from .async_client import AsyncClient  # noqa: E402  (the twin, in its own module)

__all__ = ["AsyncClient", "Client"]
