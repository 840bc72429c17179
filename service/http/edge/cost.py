"""What a request costs, in rollouts, priced once before any of it is queued.

One rule for every route: a simulated item is 1 rollout, a rendered GIF 1 plus a rollout's worth per
frame (rasterising a frame costs about what a rollout does), a PNG 1, a reward item is 1 plus the K
rollouts of its Monte-Carlo or hybrid expert, a `/dqn` call K per action (0 for the learned expert, a
network pass), a `/feedback` episode the sum of its attempts; identical items of one request run once
and are priced once. Past `VAORA_MAX_ROLLOUTS_PER_REQUEST` the
request is refused (413) before a worker sees it, so one body cannot buy minutes of CPU.
"""

from __future__ import annotations

from typing import Any

from service.errors import ItemError, item_error
from service.http.edge.types import Decoded, Limits
from service.registry import experts
from service.work.jobs import DqnJob, ExpertChoice, FeedbackJob, RenderJob, RewardJob

# The most frames a rollout GIF has: PHYRE's 1,000 steps at one frame every 6 (167), Virtual Tools' 200
# steps at one every 2 (100), CRAFT's videos (sim.craft: one frame every 6 steps) fewer.
GIF_MAX_FRAMES = 168


def same_work(job: Any) -> Any:
    """What makes two jobs the same work: the job itself when hashable (frozen dataclasses of values),
    else a key of its own (a `/dqn` job holds an array), so identical items in one request run once."""
    try:
        hash(job)
    except TypeError:
        return object()
    return job


def rollouts_of(job: Any) -> int:
    """The rollouts one decoded job will run at most (an ItemError runs none)."""
    if isinstance(job, ItemError):
        return 0
    if isinstance(job, RewardJob):
        return 1 + _per_action(job.expert)
    if isinstance(job, DqnJob):
        return len(job.actions) * _per_action(job.expert)
    if isinstance(job, FeedbackJob):
        return sum(1 if a.reward is None else rollouts_of(a.reward) for a in job.attempts)
    if isinstance(job, RenderJob):
        return 1 + GIF_MAX_FRAMES if job.fmt == "gif" else 1
    return 1  # a simulated action


def _per_action(choice: ExpertChoice) -> int:
    """Rollouts the chosen expert runs per scored action (its registry names the setting), else 0."""
    if choice.name not in experts.names():  # `outcome`: the caller's p, no rollouts
        return 0
    setting = experts.get(choice.name).rollouts
    return 0 if setting is None else int(choice.option(setting))


def priced(decoded: Decoded, limits: Limits) -> Decoded | ItemError:
    """The request as decoded, or 413 naming the setting when its rollouts pass the budget."""
    refusal = over_budget(decoded.entries, limits, decoded.path if decoded.batch else "body")
    return decoded if refusal is None else refusal


def over_budget(jobs: Any, limits: Limits, where: str) -> ItemError | None:
    """413 naming the setting when the jobs (identical ones once) cost more rollouts than one request may."""
    unique = {same_work(job): job for job in jobs if not isinstance(job, ItemError)}
    total = sum(rollouts_of(job) for job in unique.values())  # identical items run once
    if total <= limits.max_rollouts_per_request:
        return None
    return item_error("limit_exceeded", where,
                      f"{where}: {total} rollouts, limit {limits.max_rollouts_per_request} per request "
                      f"(VAORA_MAX_ROLLOUTS_PER_REQUEST; Monte-Carlo and hybrid items cost VAORA_MC_K / "
                      f"VAORA_HYBRID_K each, a GIF {1 + GIF_MAX_FRAMES})")
