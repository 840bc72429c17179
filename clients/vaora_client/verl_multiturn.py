"""verl multi-turn adapter: an agent loop that feeds `/feedback` back to the policy and lets it try again.

verl 0.9.1 has no `interactions` API (the `verl/interactions/` package and
`multi_turn.interaction_config_path` of verl 0.8 are gone; only `rl_dataset.py` still copies
`interaction_kwargs`). Its multi-turn interface is the agent loop: `rollout.agent.agent_loop_config_path`
names a YAML list of `{name, _target_, ...}` that `AgentLoopWorker` instantiates with
`hydra.utils.instantiate` for each trajectory. `VaoraFeedbackAgentLoop` is such a loop: it is verl's
`ToolAgentLoop` with one change: after each generation, the response is an attempt; the loop posts all
attempts so far to `/feedback` and, unless the episode is over, appends the feedback as the next user
message and generates again. Verl's tool path (`BaseTool.execute`) cannot do this: a response without a
tool call ends the trajectory, and a tool cannot end it when the task is solved.

The episode reward becomes `AgentLoopOutput.reward_score`, which verl uses instead of calling a reward
function; `reward_extra_info` carries `EPISODE_KEYS` (`gated`, `grounding` for GDPO).
"""

from __future__ import annotations

import asyncio
import logging
import weakref
from typing import Any

from verl.experimental.agent_loop.agent_loop import AgentLoopOutput
from verl.experimental.agent_loop.tool_agent_loop import AgentData, AgentState, ToolAgentLoop

from ._config import RetryPolicy, Timeout, url_from_env
from ._episode import EPISODE_KEYS, MAX_ATTEMPTS, FeedbackEpisode, FeedbackSettings
from ._failures import ItemErrorLog
from .client import AsyncClient
from .verl import task_of

__all__ = [
    "AGENT_NAME",
    "EPISODE_KEY",
    "EPISODE_KEYS",
    "ITEM_ERRORS",
    "MAX_ATTEMPTS",
    "VaoraFeedbackAgentLoop",
]

AGENT_NAME = "vaora_feedback"  # the name the example agent-loop YAML registers
# verl hands each trajectory's `tools_kwargs` dict to its AgentData; the episode rides in it under this
# key, so the history lives in verl's per-trajectory state and nowhere else.
EPISODE_KEY = "vaora_episode"

log = logging.getLogger(__name__)
ITEM_ERRORS = ItemErrorLog(log, "0.0")  # counts per error code of the episodes the service refused

_CLIENTS: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, dict[tuple, AsyncClient]] = (
    weakref.WeakKeyDictionary()
)


def _client(url: str, timeout_s: float | None) -> AsyncClient:
    """One client (one connection pool) per event loop and setting, shared by its trajectories."""
    per_loop = _CLIENTS.setdefault(asyncio.get_running_loop(), {})
    retry = RetryPolicy()  # the outage budget as $VAORA_RETRY_TOTAL_S is now
    key = (url, timeout_s, retry)
    if key not in per_loop:
        timeout = Timeout(read=timeout_s) if timeout_s else Timeout()
        per_loop[key] = AsyncClient(url, timeout=timeout, retry=retry)
    return per_loop[key]


class VaoraFeedbackAgentLoop(ToolAgentLoop):
    """verl's tool agent loop, where every response is an attempt fed back through `/feedback`.

    The keyword arguments come from the agent-loop YAML entry (verl passes its keys to the constructor):

    Args:
        url: Service URL; `$VAORA_URL`, then http://127.0.0.1:8000.
        max_attempts: K, attempts per episode (1 to 16). `multi_turn.max_assistant_turns` and the
            response length can end an episode sooner.
        expert, expert_split, reward, discount: As for `/feedback` (the service defaults when None).
        on_error: `raise` (an outage stops training) or `zero` (the episode scores 0.0, `error` set).
        timeout_s: Read timeout per `/feedback` request.
    """

    def __init__(
        self,
        *args: Any,
        url: str | None = None,
        max_attempts: int = 2,
        expert: str | None = None,
        expert_split: str | None = None,
        reward: str | None = None,
        discount: float | None = None,
        on_error: str = "raise",
        timeout_s: float | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        self.settings = FeedbackSettings(max_attempts, expert, expert_split, reward, discount, on_error)
        self.url = url_from_env(url)
        self.timeout_s = timeout_s

    async def run(self, sampling_params: dict[str, Any], **kwargs: Any) -> AgentLoopOutput:
        """verl's loop over one dataset row (`extra_info.task_id`, `data_source`); the episode is scored."""
        reward_model = kwargs.get("reward_model") or {}
        env, task_id = task_of(
            kwargs.get("data_source", ""), kwargs.get("extra_info"), reward_model.get("ground_truth")
        )
        episode = FeedbackEpisode(_client(self.url, self.timeout_s), env, task_id, self.settings, ITEM_ERRORS)
        tools_kwargs = {**(kwargs.get("tools_kwargs") or {}), EPISODE_KEY: episode}
        output = await super().run(sampling_params, **{**kwargs, "tools_kwargs": tools_kwargs})
        output.reward_score = episode.score
        output.extra_fields["reward_extra_info"] = episode.summary()
        output.extra_fields["vaora_attempts"] = list(episode.attempts)
        output.extra_fields["vaora_feedback"] = list(episode.feedback)
        return output

    async def _handle_generating_state(
        self, agent_data: AgentData, sampling_params: dict[str, Any], ignore_termination: bool = False
    ) -> AgentState:
        # verl generates, merges the tokens and appends the assistant message; then the response is judged.
        await super()._handle_generating_state(agent_data, sampling_params, ignore_termination)
        episode: FeedbackEpisode = agent_data.tools_kwargs[EPISODE_KEY]
        completion = self.tokenizer.decode(agent_data.response_ids, skip_special_tokens=True)
        turn = await episode.attempt(completion)
        agent_data.turn_scores.append(turn.score)
        # verl stops on a tool-less response; here that is the usual case, so only verl's own budgets
        # (response length, turn caps) and the episode's end stop the loop. A tool call in the response
        # is part of the attempt, not run.
        if turn.done or not self._room_for_feedback(agent_data):
            return AgentState.TERMINATED
        agent_data.tool_calls = []
        return await self._append_feedback(agent_data, turn.text)

    def _room_for_feedback(self, agent_data: AgentData) -> bool:
        """verl's own stop conditions of `_handle_generating_state`, less the no-tool-call one."""
        if len(agent_data.response_mask) >= self.response_length:
            return False
        if self.max_assistant_turns and agent_data.assistant_turns >= self.max_assistant_turns:
            return False
        return not (self.max_user_turns and agent_data.user_turns >= self.max_user_turns)

    async def _append_feedback(self, agent_data: AgentData, text: str) -> AgentState:
        """The feedback as the next user turn (masked out of the loss), as verl appends a tool response."""
        previous = list(agent_data.messages)
        agent_data.messages.append({"role": "user", "content": text})
        schemas = getattr(agent_data, "_active_tool_schemas", self.tool_schemas)
        merge_result, response_mask, response_logprobs = await self.ct_merge_context_msg(
            previous,
            agent_data.messages,
            agent_data.prompt_ids,
            agent_data.response_mask,
            agent_data.response_logprobs or None,
            tools=schemas,
        )
        if len(response_mask) >= self.response_length:
            return AgentState.TERMINATED  # no room left to answer: the episode ends on its last attempt
        agent_data.prompt_ids = merge_result.token_ids
        agent_data.response_mask = response_mask
        if agent_data.response_logprobs:
            agent_data.response_logprobs = response_logprobs or []
        agent_data.user_turns += 1
        return AgentState.GENERATING
