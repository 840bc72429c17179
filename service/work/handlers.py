"""The dispatcher of a worker: `run_job` sends each job to its handler (errors as values, never raised).

The reward core is `service.work.reward`, the multi-turn one `service.work.feedback`; the simulate,
render and expert handlers are small enough to live here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from service.errors import ItemError, from_sim_error, item_error
from service.work.craft import run_craft_reward
from service.work.feedback import run_feedback
from service.work.gate import ExpertUnavailableError
from service.work.jobs import Done, DqnJob, Encoded, RenderJob, SimulateJob
from service.work.reward import expert_rollouts, outcome_value, run_reward
from service.work.state import outcome_of, worker_state


def pool_error(code: str, message: str) -> ItemError:
    """The pool's own failures (crash, timeout, shutdown, internal) as ItemErrors."""
    return item_error(code, "request", message)


def run_job(job: Any) -> Done | ItemError:
    """Run one job; every failure comes back as an ItemError, never an exception."""
    from sim.errors import SimError

    try:
        return _HANDLERS[job.kind](job)
    except SimError as exc:
        return from_sim_error(exc)
    except ExpertUnavailableError as exc:
        return item_error("expert_unavailable", "expert", str(exc))


def _simulate(job: SimulateJob) -> Done:
    import sim

    env = sim.get(job.env)
    space = job.action_space or env.action_spaces[0]  # the default when none was given, said in the answer
    outcome, hit = outcome_of(env, job.task_id, job.action, space, job.tool)
    value = Encoded.of(outcome_value(outcome, job.action, space))
    return Done(value, rollouts=0 if hit else 1, cache_hits=int(hit))


def _render(job: RenderJob) -> Done:
    import sim

    env = sim.get(job.env)
    space = job.action_space or env.action_spaces[0]
    if job.fmt == "png":
        return Done(env.render_png(job.task_id, job.action, None if job.action is None else space, tool=job.tool))
    return Done(env.render_gif(job.task_id, job.action or (), space, tool=job.tool), rollouts=1)


def _dqn(job: DqnJob) -> Done | ItemError:
    import sim

    sim.get(job.env).scene(job.task_id)  # unknown task ids raise UnknownTaskError
    p = worker_state().gate.p_success(job.expert, job.task_id, job.actions, job.action_space)
    p = np.clip(np.nan_to_num(p, nan=0.0), 0.0, 1.0)
    value: dict[str, Any] = {
        "env": job.env,
        "task_id": job.task_id,
        "action_space": job.action_space,
        "expert": job.expert.name,
        "expert_split": job.expert.split,
        "p_success": p.tolist(),
    }
    if job.top_k is not None:
        order = np.argsort(-p, kind="stable")[: job.top_k]
        value["top_k"] = [
            {"index": int(i), "action": job.actions[int(i)].tolist(), "p_success": float(p[int(i)])}
            for i in order
        ]
    return Done(value, rollouts=expert_rollouts(job.expert, len(job.actions)))



_HANDLERS = {"simulate": _simulate, "render": _render, "reward": run_reward, "dqn": _dqn, "feedback": run_feedback,
             "craft_reward": run_craft_reward}
