"""The worker's multi-turn handler: score every completion attempt, replay the latest, feed it back.

Stateless: the trainer sends the whole episode each turn. Completion attempts are scored exactly as
`/reward` scores them (the per-worker outcome cache makes re-sent attempts cheap); the latest attempt
is replayed with frames for its feedback text and key frames (`sim.narration`).
"""

from __future__ import annotations

import base64
from typing import Any

from service.errors import ItemError, from_sim_error
from service.vaora.episode import episode_reward
from service.work.jobs import Done, FeedbackJob
from service.work.reward import COMPLETION_SPACE, outcome_value, reward_value, score_job
from sim.errors import SimError
from sim.narration import feedback


def run_feedback(job: FeedbackJob) -> Done | ItemError:
    """The feedback answer of an episode's latest attempt, or the first failing attempt's error."""
    import sim

    env = sim.get(job.env)
    env.scene(job.task_id)  # unknown task ids raise UnknownTaskError
    turns, rollouts, hits = [], 0, 0
    for i, attempt in enumerate(job.attempts):
        if attempt.reward is None:
            continue
        scored = score_job(attempt.reward)
        if isinstance(scored, ItemError):
            return scored.at(f"attempts.{i}")
        turns.append(scored)
        rollouts, hits = rollouts + scored.rollouts, hits + scored.cache_hits
    last = job.attempts[-1]
    from sim.action_spaces import range_text

    value: dict[str, Any] = {"env": job.env, "task_id": job.task_id, "turn": len(job.attempts),
                             "reward": None, "episode": None}
    if last.reward is not None:
        value["reward"] = reward_value(last.reward, turns[-1])
        reasoning = turns[-1].reasoning
        action, space, tool = reasoning.action, COMPLETION_SPACE, last.reward.tool
        unplayable = reasoning.action_error
    else:
        action, space, tool = last.action, last.action_space or env.action_spaces[0], last.tool
        unplayable = None
    if len(turns) == len(job.attempts):  # every attempt is a completion: the episode has a reward
        value["episode"] = episode_reward([t.breakdown for t in turns], job.discount, job.preset).to_dict()
    value["action_space"] = space  # the space the latest attempt's action was read in
    if unplayable is not None:
        allowed = range_text(job.env, space) if unplayable == "out_of_range" else None
        why = unplayable if not allowed else (
            f"{unplayable}: outside the allowed range of the {space} action space ({allowed})")
        value.update(text=f"Your <action> could not be used ({why}); nothing was simulated.",
                     frames=[], outcome=None, status=None)
        return Done(value, rollouts=rollouts, cache_hits=hits)
    try:
        replay = env.replay(job.task_id, action, space, tool)
    except SimError as exc:  # the latest attempt's own action: named at its place in the episode
        return from_sim_error(exc).at(f"attempts.{len(job.attempts) - 1}")
    said = feedback(replay, space)
    outcome = outcome_value(replay.outcome, action, space)  # as /simulate answers it
    value.update(text=said.text, outcome=outcome, status=outcome["action_status"], frames=[
        {"name": key.name, "step": key.step, "png": base64.b64encode(key.png).decode("ascii")}
        for key in said.frames
    ] if job.frames else [])
    return Done(value, rollouts=rollouts + 1, cache_hits=hits)
