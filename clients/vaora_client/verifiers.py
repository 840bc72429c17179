"""verifiers 0.4 (prime-rl's environments): VAORA tasks as a `Taskset`, scored by the service.

`load_environment(env="phyre", split=..., base_url=..., reward=...)` gives a `VaoraTaskset`: one task per
task id of the split (loaded lazily: `taskset.take(n)` asks the service for n prompts), each a user
message with the prompt's text and the scene image. Its rubric is one `@vf.reward` per GDPO component,
`vaora_gated` and `vaora_grounding`, weighted as the chosen preset weighs them (grounding 0 in `eg` and
`binary`), and one metric per other component (`vaora_placement`, `vaora_collision`, `vaora_p_success`,
`vaora_success`, `vaora_format_ok`), so a GDPO trainer can normalise each component on its own.

Single-turn (`multi_turn=False`): the completion is scored by `/reward`. Multi-turn: `VaoraEnv` sends
each reply to `/feedback` and the feedback text back as the next user turn, until a reply solves the task
or `max_attempts` are used; the episode is scored by `/feedback`'s episode reward.

Outages: every call goes through vaora-client's outage policy (429/5xx and dropped connections retried
for `$VAORA_RETRY_TOTAL_S`, 600 s by default, read when each client is made), then raises
(`ServiceUnavailableError`, `ConnectError`...): verifiers records the rollout as errored, never as 0.
Needs `pip install 'vaora-client[verifiers]'`; nothing here imports the server.
"""

from __future__ import annotations

import base64
from collections.abc import Iterator
from typing import Any

import verifiers.v1 as vf
from verifiers.v1.configs.task import RewardFunctionConfig

from ._episode import MAX_ATTEMPTS
from .client import AsyncClient, Client

GDPO_REWARDS = ("gated", "grounding")  # the two GDPO components (docs/reward.md); their sum is `score`
METRICS = ("placement", "collision", "p_success", "success", "format_ok")
# Presets whose second GDPO component is always 0 (the service's presets: `eg` keeps the gate alone,
# `binary` pays the simulator's success): their rubric weighs grounding 0.
NO_GROUNDING = ("eg", "binary")
IMAGE_MARK = "<image>"  # where the prompt text puts the scene (GET /tasks/{env}/{id}/prompt)


class VaoraData(vf.TaskData):
    """One task: its env and id, and the episode settings its scoring uses."""

    env: str
    task_id: str


class VaoraConfig(vf.TasksetConfig):
    """Which tasks load and how they are scored."""

    env: str = "phyre"
    split: str | None = None
    """e.g. `cross1-test`; None: every task of `env`."""
    base_url: str | None = None
    """The service; None: `VAORA_URL` or the client's default."""
    reward: str | None = None
    """The reward preset (`vaora`, `vaora-rg`, `eg`, `binary`...); None: the service's default."""
    expert: str | None = None
    """Who gives p (`dqn`, `mc`, `hybrid`, `sim`, `none`); None: the service's default."""
    multi_turn: bool = False
    max_attempts: int = 3
    """K of a multi-turn episode (the first attempt included)."""
    discount: float | None = None
    """The episode reward's factor per extra attempt; None: the service's (0.8)."""


class VaoraTask(vf.Task[VaoraData, vf.State, vf.TaskConfig]):
    """A VAORA task; `score` asks the service once per trace (the `vaora` metric), the rewards read it."""

    settings: VaoraConfig = VaoraConfig()

    @vf.metric(priority=1)
    async def vaora(self, trace: vf.Trace) -> dict[str, float]:
        """Every component of this rollout from the service: `/reward` of the reply, or `/feedback`'s
        episode reward over all replies (multi-turn)."""
        data, settings = self.data, self.settings
        replies = [message.content or "" for message in trace.assistant_messages] or [""]
        async with AsyncClient(settings.base_url) as client:
            if not settings.multi_turn:
                breakdown = await client.reward(data.env, data.task_id, replies[-1], expert=settings.expert,
                                                reward=settings.reward)
                gated, grounding = breakdown.gated, breakdown.grounding
            else:
                answer = await client.feedback(data.env, data.task_id, [{"completion": r} for r in replies],
                                               expert=settings.expert, reward=settings.reward,
                                               discount=settings.discount, frames=False)
                breakdown = answer.reward
                gated, grounding = float(answer.episode["gated"]), float(answer.episode["grounding"])
        parts = {f"vaora_{name}": float(breakdown.component(name)) for name in METRICS}
        return {**parts, "vaora_gated": float(gated), "vaora_grounding": float(grounding)}

    @vf.reward(weight=1.0)
    async def vaora_gated(self, trace: vf.Trace) -> float:
        """The first GDPO component: p (1 + r_P + r_C) in `vaora` (discounted per extra attempt)."""
        return trace.metrics["vaora_gated"]

    @vf.reward(weight=1.0)
    async def vaora_grounding(self, trace: vf.Trace) -> float:
        """The second GDPO component: r_G in `vaora` (0 in `eg` and `binary`)."""
        return trace.metrics["vaora_grounding"]


def rubric_weights(reward: str | None) -> dict[str, float]:
    """The rubric's weight per reward function for a preset."""
    return {"vaora_gated": 1.0, "vaora_grounding": 0.0 if reward in NO_GROUNDING else 1.0}


def _prompt(text: str, png: bytes) -> list[vf.UserMessage]:
    before, _, after = text.partition(IMAGE_MARK)
    url = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    image = vf.ImageUrlContentPart(image_url=vf.ImageUrlSource(url=url))
    parts: list[Any] = [vf.TextContentPart(text=before), image]
    if after:
        parts.append(vf.TextContentPart(text=after))
    return [vf.UserMessage(content=parts)]


class VaoraTaskset(vf.Taskset[VaoraTask, VaoraConfig]):
    """The tasks of one env and split, each with its prompt (text and image) from the service."""

    def load(self) -> Iterator[VaoraTask]:
        """Yield one task per id, asking the service for its prompt and image when it is reached."""
        config = self.config
        weights = rubric_weights(config.reward)
        task_config = vf.TaskConfig(rewards={name: RewardFunctionConfig(weight=w)
                                             for name, w in weights.items()})
        with Client(config.base_url) as client:
            for task_id in client.tasks(config.env, split=config.split):
                prompt = client.prompt(config.env, task_id).text
                data = VaoraData(id=task_id, name=f"{config.env}/{task_id}", env=config.env, task_id=task_id,
                                 prompt=_prompt(prompt, client.image(config.env, task_id)))
                task = VaoraTask(data, task_config)
                task.settings = config
                yield task


class VaoraEnv(vf.SingleAgentEnv):
    """Multi-turn: each reply goes to `/feedback`, its text comes back as the next user turn, until a reply
    solves the task or `max_attempts` are used. Single-turn tasksets play one reply, as `SingleAgentEnv`."""

    async def run(self, task: vf.Task, agents: vf.Agents) -> None:
        settings: VaoraConfig = getattr(task, "settings", VaoraConfig())
        if not settings.multi_turn:
            await super().run(task, agents)
            return
        data = task.data
        replies: list[str] = []
        async with AsyncClient(settings.base_url) as client, \
                agents.agent.interaction(task) as interaction:
            segment = await interaction.turn()
            while not segment.terminated:
                replies.append(segment.last_reply)
                answer = await client.feedback(data.env, data.task_id, [{"completion": r} for r in replies],
                                               expert=settings.expert, reward=settings.reward,
                                               discount=settings.discount, frames=False)
                if answer.status == "SOLVED" or len(replies) >= settings.max_attempts:
                    break
                segment = await interaction.turn(answer.text)


def load_environment(
    env: str = "phyre", split: str | None = None, base_url: str | None = None, reward: str | None = None, *,
    expert: str | None = None, multi_turn: bool = False, max_attempts: int = 3, discount: float | None = None,
) -> VaoraTaskset:
    """The VAORA taskset of `env` (one split, or every task) scored by the service at `base_url`.

    Args:
        env: `phyre` or `vtools`. split: e.g. `cross1-test` (None: every task).
        base_url: the service (None: `VAORA_URL` or the client's default).
        reward: the reward preset (None: the service's default); the rubric's weights follow it.
        expert: who gives p (None: the service's default).
        multi_turn: play up to `max_attempts` replies with `/feedback` between them (run with `VaoraEnv`).
        discount: the episode reward's factor per extra attempt (None: the service's).
    """
    if not 1 <= max_attempts <= MAX_ATTEMPTS:
        raise ValueError(f"max_attempts must be in 1..{MAX_ATTEMPTS}, got {max_attempts!r}")
    if discount is not None and not 0 < discount <= 1:
        raise ValueError(f"discount must be in (0, 1], got {discount!r}")
    config = VaoraConfig(env=env, split=split, base_url=base_url, reward=reward, expert=expert,
                         multi_turn=multi_turn, max_attempts=max_attempts, discount=discount)
    return VaoraTaskset(config)


__all__ = ["VaoraEnv", "VaoraTaskset", "load_environment", "rubric_weights"]
