"""Pass@k with feedback: multi-turn episodes, each attempt made after seeing what the earlier ones did,
scored through `/feedback` (the independent-attempts Pass@k is `passk`)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .client import Client
from .errors import ItemError
from .models import FeedbackItem
from .passk import DEFAULT_ENV, DEFAULT_KS, check_task_ids

__all__ = [
    "Episode",
    "EpisodeScore",
    "FeedbackPassAtK",
    "episodes_of",
    "feedback_pass_at_k",
    "feedback_table",
    "score_episodes",
]



@dataclass(frozen=True, slots=True)
class Episode:
    """One line of an episodes file: a task and its attempts in the order the policy made them.

    Args:
        env: Environment name.
        task_id: Task id.
        attempts: Each `{"completion": text}` or `{"action": [...], "action_space": ..., "tool"?: ...}`.
    """

    env: str
    task_id: str
    attempts: tuple[Mapping[str, Any], ...]


@dataclass(frozen=True, slots=True)
class EpisodeScore:
    """What `/feedback` said of an episode's first K attempts.

    Args:
        episode: The episode.
        solved_at: The first solving attempt (1-based), None when none of the scored ones solved.
        scored: Attempts scored (up to the first solve, at most K).
        reward: `/feedback`'s episode reward of those attempts (None with a bare action or an error).
        error: The service's refusal of an attempt (that attempt and the rest count as failed).
    """

    episode: Episode
    solved_at: int | None
    scored: int
    reward: Mapping[str, Any] | None
    error: Any = None


def episodes_of(records: Sequence[Mapping[str, Any]]) -> list[Episode]:
    """Episodes from the lines of a file; ValueError naming the first line that is not one."""
    check_task_ids(records)
    out = []
    for number, record in enumerate(records, start=1):
        attempts = record.get("attempts")
        if not isinstance(attempts, list) or not attempts or not all(isinstance(a, Mapping) for a in attempts):
            raise ValueError(
                f"record {number}: attempts must be a non-empty list of objects ({{completion}} or "
                f"{{action, action_space}}), got {str(attempts)[:200]}"
            )
        out.append(Episode(str(record.get("env", DEFAULT_ENV)), str(record["task_id"]), tuple(attempts)))
    return out


@dataclass(frozen=True, slots=True)
class FeedbackPassAtK:
    """Pass@k with feedback of one environment's episodes.

    Args:
        env: Environment name.
        tasks: Distinct tasks.
        episodes: Episodes (lines).
        attempts: Attempts scored (each episode up to its first solve, at most K).
        shortest: Fewest attempts any episode has; below k its missing attempts count as failed.
        pass_at: k -> share of episodes solved within their first k attempts (0..1).
        errors: Episodes the service refused an attempt of (that attempt and the rest count as failed).
        reward_mean: Mean `/feedback` episode score of the episodes that have one (all-completion ones).
    """

    env: str
    tasks: int
    episodes: int
    attempts: int
    shortest: int
    pass_at: Mapping[int, float]
    errors: int
    reward_mean: float | None

    def percent(self) -> dict[int, float]:
        """Pass@k in percent."""
        return {k: 100.0 * v for k, v in self.pass_at.items()}


def feedback_pass_at_k(scores: Sequence[EpisodeScore], ks: Sequence[int] = DEFAULT_KS) -> list[FeedbackPassAtK]:
    """Pass@k with feedback per environment: the share of episodes solved within their first k attempts.

    With one episode per task this is the paper's Pass@k (the share of tasks solved within k
    attempts), the attempts made after seeing the feedback of the earlier ones.
    """
    by_env: dict[str, list[EpisodeScore]] = defaultdict(list)
    for score in scores:
        by_env[score.episode.env].append(score)
    out = []
    for env in sorted(by_env):
        group = by_env[env]
        rewards = [float(s.reward["score"]) for s in group if s.reward is not None]
        out.append(
            FeedbackPassAtK(
                env=env,
                tasks=len({s.episode.task_id for s in group}),
                episodes=len(group),
                attempts=sum(s.scored for s in group),
                shortest=min(len(s.episode.attempts) for s in group),
                pass_at={
                    k: sum(s.solved_at is not None and s.solved_at <= k for s in group) / len(group) for k in ks
                },
                errors=sum(s.error is not None for s in group),
                reward_mean=sum(rewards) / len(rewards) if rewards else None,
            )
        )
    return out


def feedback_table(results: Sequence[FeedbackPassAtK]) -> str:
    """Pass@k with feedback as a fixed-width table, in percent, with the mean episode reward."""
    ks = sorted({k for r in results for k in r.pass_at})
    head = f"{'env':<10}{'tasks':>7}{'episodes':>10}{'attempts':>10}{'errors':>8}"
    rows = [head + "".join(f"{f'Pass@{k} %':>11}" for k in ks) + f"{'reward':>9}"]
    for r in results:
        percent = r.percent()
        reward = "-" if r.reward_mean is None else f"{r.reward_mean:.4f}"
        rows.append(
            f"{r.env:<10}{r.tasks:>7}{r.episodes:>10}{r.attempts:>10}{r.errors:>8}"
            + "".join(f"{percent[k]:>11.2f}" for k in ks)
            + f"{reward:>9}"
        )
        if r.errors:
            rows.append(f"  note: {r.errors} episodes had an attempt the service refused; failed from there on")
        if r.shortest < max(ks):
            rows.append(
                f"  note: some episode has only {r.shortest} attempts; Pass@k for k > {r.shortest} counts "
                "the missing attempts as failures"
            )
    return "\n".join(rows)


def score_episodes(
    client: Client, episodes: Sequence[Episode], turns: int, *, expert: str | None = None,
    reward: str | None = None, expert_split: str | None = None,
) -> list[EpisodeScore]:
    """Score each episode's first `turns` attempts through `/feedback`, stopping at its first solve.

    Round j sends, in one batch, attempts 1..j of every episode still unsolved (the service is
    stateless and re-simulates nothing it has cached), so at most `turns` batched requests are made.
    """
    solved_at: list[int | None] = [None] * len(episodes)
    scored = [0] * len(episodes)
    rewards: list[Mapping[str, Any] | None] = [None] * len(episodes)
    errors: list[ItemError | None] = [None] * len(episodes)
    active = list(range(len(episodes)))
    for j in range(1, turns + 1):
        active = [i for i in active if len(episodes[i].attempts) >= j]
        if not active:
            break
        items = [
            FeedbackItem(episodes[i].env, episodes[i].task_id, episodes[i].attempts[:j], expert=expert,
                         expert_split=expert_split, reward=reward, frames=False)
            for i in active
        ]
        still = []
        for i, answer in zip(active, client.feedback_batch(items), strict=True):
            if isinstance(answer, ItemError):
                errors[i] = answer  # this attempt could not be scored: it and the rest count as failed
                continue
            scored[i], rewards[i] = j, answer.episode
            if answer.status == "SOLVED":
                solved_at[i] = j
            else:
                still.append(i)
        active = still
    return [
        EpisodeScore(e, solved_at[i], scored[i], None if errors[i] else rewards[i], errors[i])
        for i, e in enumerate(episodes)
    ]
