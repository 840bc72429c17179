"""TRL multi-turn adapter: a GRPOTrainer `environment_factory` episode played through `/feedback`, and its reward.

TRL (1.20) builds one environment per rollout, calls `reset(**row)` with the dataset row, exposes the
environment's public methods as tools, and runs its own tool-call loop: the policy calls `attempt`, the
tool's answer (the attempt's feedback) is appended as a tool message, the policy generates again. The
service is stateless, so the environment holds the episode's attempts and sends them all each turn.
"""

from __future__ import annotations

import asyncio
import base64
import io
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from ._episode import MAX_ATTEMPTS, EpisodeState, check_attempts, episode_refused
from ._failures import ItemErrorLog, is_outage, outage
from .errors import HTTPStatusError, ItemError, MissingExtraError, VaoraError
from .models import Feedback
from .trl import ServiceSettings, _client, completion_text

__all__ = [
    "EPISODE_COMPONENTS",
    "EpisodeSettings",
    "ITEM_ERRORS",
    "MAX_ATTEMPTS",
    "VaoraEpisode",
    "VaoraEpisodeReward",
    "episode_factory",
    "episode_reward_funcs",
]

DEFAULT_TURNS = 3  # K when the row has no turns column: the paper's middle Pass@k (k in {1, 3, 5})
EPISODE_COMPONENTS = ("gated", "grounding", "score")  # the fields of `/feedback`'s `episode`
GUIDE = (
    "\n\nYou have {turns} attempt(s). Call the `attempt` tool with your full answer; after each attempt you "
    "are told what your action did, and you may try again until one solves the task."
)
log = logging.getLogger(__name__)
ITEM_ERRORS = ItemErrorLog(log, "None")  # episodes the service refused (unknown task, too long, ...)
OUTAGES = ItemErrorLog(log, "None")  # with on_error=None: episodes the service did not answer


@dataclass(frozen=True, slots=True)
class EpisodeSettings:
    """How episodes reach the service and how long they are. Hashable and picklable.

    Args:
        service: URL, expert, reward preset, timeouts, column names and outage policy, as for the
            single-turn reward functions (`vaora_client.trl.ServiceSettings`).
        turns: K, the attempts an episode may use, when the row has no `turns_column` (1..MAX_ATTEMPTS).
        turns_column: Dataset column with each row's K.
        discount: The episode reward's factor per extra attempt; the service default (0.8) when None.
        frames: Give the policy the key frames (PNG) with the text, as TRL's multimodal tool answer
            (needs pillow, the `datasets` extra); text only when False.
        guide: Append to the prompt how many attempts there are and how to make one.
    """

    service: ServiceSettings = field(default_factory=ServiceSettings)
    turns: int = DEFAULT_TURNS
    turns_column: str = "turns"
    discount: float | None = None
    frames: bool = False
    guide: bool = True

    def __post_init__(self) -> None:
        _check_turns(self.turns, "turns")


def _check_turns(value: Any, name: str) -> int:
    return check_attempts(value, name)  # K: 1..MAX_ATTEMPTS, the one limit of /feedback


class VaoraEpisode:
    """One K-attempt episode of one task, for `GRPOTrainer(environment_factory=episode_factory(...))`.

    TRL exposes every public method as a tool, so `attempt` is the only one; the state is in properties.
    An instance is reused across rollouts; `reset` starts a new episode.

    Args:
        settings: Service and episode settings.
    """

    def __init__(self, settings: EpisodeSettings | None = None) -> None:
        self.settings = settings or EpisodeSettings()
        self._env = self._task_id = ""
        self._turns = self.settings.turns
        self._state = EpisodeState(self._turns)  # the one episode state machine (vaora_client._episode)

    def reset(self, **row: Any) -> str | None:
        """Start an episode from a dataset row: its task id, env and K columns (others are ignored).

        Raises:
            ValueError: The row has no task id, or a K outside 1..16 (a dataset mistake, not a policy's).
        """
        service = self.settings.service
        task_id = row.get(service.task_id_column)
        if task_id is None or not str(task_id).strip():
            raise ValueError(f"the row has no {service.task_id_column!r} (the task id): {sorted(row)}")
        turns = row.get(self.settings.turns_column)
        self._turns = self.settings.turns if turns is None else _check_turns(turns, self.settings.turns_column)
        self._env, self._task_id = str(row.get(service.env_column) or service.default_env), str(task_id)
        self._state = EpisodeState(self._turns)
        return GUIDE.format(turns=self._turns) if self.settings.guide else None

    async def attempt(self, answer: str) -> str | list[dict[str, Any]]:
        """Play one attempt at the puzzle and see what your action did.

        Args:
            answer: Your full answer, as the task asks for it: the reasoning sections and the action in
                <action>...</action>.

        Returns:
            What happened: where the object was placed, whether the task was solved (and why not), what
            it hit first, how the goal object moved, and where the goal objects ended.
        """
        # TRL runs async tools of all rollouts together; the HTTP call itself is blocking.
        return await asyncio.to_thread(self._play, answer)

    @property
    def task(self) -> tuple[str, str]:
        """(env, task id) of the current episode."""
        return self._env, self._task_id

    @property
    def turns(self) -> int:
        """K: the attempts this episode may use."""
        return self._turns

    @property
    def attempts(self) -> tuple[Mapping[str, Any], ...]:
        """The attempts sent so far (`{"completion": text}`), first first."""
        return tuple(self._state.attempts)

    @property
    def feedbacks(self) -> tuple[Feedback, ...]:
        """The service's answer to each attempt, in order."""
        return tuple(self._state.answers)

    @property
    def over(self) -> bool:
        """True once an attempt solved the task, K attempts were made, or the service failed."""
        return self._state.over

    @property
    def episode(self) -> Mapping[str, Any] | None:
        """The episode reward of the attempts so far (`gated`, `grounding`, `score`, `ended_at`, ...)."""
        return self._state.episode

    def _play(self, answer: Any) -> str | list[dict[str, Any]]:
        if self.over:
            return "The episode is over; this attempt is not scored."
        # A model may pass a number or an object; the service scores whatever text it is (format_ok false).
        attempts = self._state.send({"completion": answer if isinstance(answer, str) else str(answer)})
        service = self.settings.service
        try:
            feedback = _client(service).feedback(
                self._env,
                self._task_id,
                attempts,
                expert=service.expert,
                expert_split=service.expert_split,
                reward=service.reward,
                discount=self.settings.discount,
                frames=self.settings.frames,
            )
        except VaoraError as exc:
            # TRL turns a tool's exception into a message to the policy and goes on, so the failure is
            # kept here and the reward function acts on it (raise, or leave the episode out).
            self._state.failed(exc)
            if is_outage(exc):
                return "The reward service did not answer; this attempt was not scored."
            if episode_refused(exc):
                ITEM_ERRORS.record(_as_item_error(exc))
            return f"The reward service refused this attempt: {exc.message}"
        self._state.answered(feedback)
        return _answer(feedback) if self.settings.frames else feedback.text

    def _reward(self, completion: Any) -> Mapping[str, Any] | None:
        """The episode reward; a policy that never called the tool made one attempt: its own text.

        Raises:
            ServiceUnavailableError: The service did not answer (unless `on_error=None`: then None).
            VaoraError: The service refused a setting (expert, preset, ...), which every episode shares.
        """
        if not self._state.attempts and self._state.failure is None:
            self._play(_assistant_text(completion))
        failure = self._state.failure
        if failure is None:
            return self.episode
        if is_outage(failure):
            if self.settings.service.on_error is not None:
                raise outage(failure, 1, "leave such episodes out with on_error=None") from failure
            OUTAGES.record(ItemError(failure.message, index=0, code="unavailable", context=failure.context))
            return None
        if not episode_refused(failure):
            raise failure
        return None


def _as_item_error(exc: VaoraError) -> ItemError:
    if isinstance(exc, ItemError):
        return exc
    code = exc.code if isinstance(exc, HTTPStatusError) else None
    field_ = exc.field if isinstance(exc, HTTPStatusError) else None
    return ItemError(exc.message, index=0, code=code, field=field_, context=exc.context)


def _assistant_text(completion: Any) -> str:
    """The policy's own text of a TRL completion (tool messages left out)."""
    if isinstance(completion, str):
        return completion
    return completion_text([m for m in completion or () if not isinstance(m, dict) or m.get("role") != "tool"])


def _answer(feedback: Feedback) -> list[dict[str, Any]]:
    """The feedback as TRL's multimodal tool answer: the key frames, then the text."""
    try:
        from PIL import Image
    except ImportError as exc:
        raise MissingExtraError("frames=True needs pillow: pip install 'vaora-client[datasets]'") from exc
    images = [
        {"type": "image", "image": Image.open(io.BytesIO(base64.b64decode(frame["png"]))).convert("RGB")}
        for frame in feedback.frames
    ]
    return [*images, {"type": "text", "text": feedback.text}]


class VaoraEpisodeReward:
    """A GRPOTrainer reward function: one component of each rollout's episode reward.

    `reward(prompts, completions, environments=[...], **columns)` returns the `/feedback` episode's
    `component` per rollout, or None where the service refused the episode (TRL leaves it out as NaN).
    An outage raises `ServiceUnavailableError` unless the settings say `on_error=None`.

    Args:
        component: `gated`, `grounding` or `score` (their sum).
    """

    def __init__(self, component: str) -> None:
        if component not in EPISODE_COMPONENTS:
            raise ValueError(f"unknown component {component!r}; known: {', '.join(EPISODE_COMPONENTS)}")
        self.component = component
        self.__name__ = f"vaora_episode_{component}"

    def __repr__(self) -> str:
        return f"VaoraEpisodeReward({self.component!r})"

    def __call__(
        self,
        prompts: Sequence[Any],
        completions: Sequence[Any],
        environments: Sequence[VaoraEpisode] | None = None,
        **columns: Any,
    ) -> list[float | None]:
        """Score a step's episodes; other TRL keywords (`completion_ids`, `trainer_state`, ...) are ignored."""
        if environments is None:
            raise ValueError("no environments: pass environment_factory=episode_factory(...) to GRPOTrainer")
        episodes = [env._reward(c) for env, c in zip(environments, completions, strict=True)]
        log_metric: Callable[[str, float], None] | None = columns.get("log_metric")
        if log_metric is not None and self.component == EPISODE_COMPONENTS[0]:
            n = max(1, len(episodes))
            log_metric("vaora/failed_fraction", sum(e is None for e in episodes) / n)
            log_metric("vaora/solved_fraction", sum(bool(e and e["solved"]) for e in episodes) / n)
            log_metric("vaora/attempts_mean", sum(len(env.attempts) for env in environments) / n)
        return [None if e is None else float(e[self.component]) for e in episodes]


def episode_factory(
    *, turns: int = DEFAULT_TURNS, discount: float | None = None, frames: bool = False, guide: bool = True,
    turns_column: str = "turns", **service: Any,
) -> Callable[[], VaoraEpisode]:
    """A picklable `environment_factory` for GRPOTrainer: each call makes a `VaoraEpisode`.

    Args:
        turns: K when the dataset has no `turns_column`.
        discount: Per extra attempt (service default 0.8).
        frames: Give the policy the key frames too.
        guide: Tell the policy in the prompt how many attempts it has.
        turns_column: Dataset column with K.
        **service: `ServiceSettings` fields (url, expert, expert_split, reward, timeout_s, on_error, ...).
    """
    settings = EpisodeSettings(ServiceSettings(**service), turns, turns_column, discount, frames, guide)
    return partial(VaoraEpisode, settings)


def episode_reward_funcs(components: Sequence[str] = ("gated", "grounding")) -> list[VaoraEpisodeReward]:
    """Reward functions for `GRPOTrainer(reward_funcs=...)`, in order (match `GRPOConfig.reward_weights`)."""
    return [VaoraEpisodeReward(component) for component in components]

