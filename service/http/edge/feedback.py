"""The edge of `POST /feedback`: an episode becomes one FeedbackJob, each completion attempt a RewardJob."""

from __future__ import annotations

from typing import Any

from service.errors import ItemError
from service.http.edge.reward import reward_job
from service.http.edge.types import Decoded, Limits, read_jobs
from service.http.schemas.feedback import FeedbackItemIn
from service.http.schemas.requests import RewardItemIn
from service.http.strict import field_path
from service.work.jobs import Attempt, FeedbackJob


def read_feedback(body: Any, limits: Limits) -> Decoded | ItemError:
    """One episode or a batch of episodes; each becomes its FeedbackJob or its error."""
    return read_jobs(body, limits, FeedbackItemIn, feedback_job)


def feedback_job(item: FeedbackItemIn, limits: Limits, prefix: tuple[Any, ...] = ()) -> FeedbackJob | ItemError:
    """Every decision about an episode, once: each completion attempt decided as a `/reward` item."""
    attempts = []
    for i, attempt in enumerate(item.attempts):
        if attempt.completion is None:
            attempts.append(Attempt(action=tuple(attempt.action or ()), action_space=attempt.action_space,
                                    tool=attempt.tool))
            continue
        reward = RewardItemIn.model_construct(  # already validated field by field, as FeedbackItemIn
            env=item.env, task_id=item.task_id, completion=attempt.completion, expert=item.expert,
            expert_split=item.expert_split, reward=item.reward, config=item.config, tool=attempt.tool,
            outcome=None)
        job = reward_job(reward, limits, (*prefix, "attempts", i))
        if isinstance(job, ItemError):
            return job
        attempts.append(Attempt(reward=job, tool=attempt.tool))
    if any(a.action is not None and len(a.action) > limits.max_action_values for a in attempts):
        where = field_path(prefix, "attempts")
        return ItemError("invalid", where, f"{where}: an action has more than {limits.max_action_values} values")
    return FeedbackJob(env=item.env, task_id=item.task_id, attempts=tuple(attempts), discount=item.discount,
                       preset=item.reward or limits.reward, frames=item.frames)
