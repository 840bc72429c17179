"""The stateful episode every protocol adapter drives: start on a task, attempt, read the state.

Protocol-neutral (OpenEnv, MCP): the adapters only translate. An attempt re-sends the episode's whole
attempt list through the `/feedback` path (the same edge decoding, the same pool jobs), so the numbers
of a stored episode are `/feedback`'s for the same attempts, and a worker that died between two steps
costs nothing: any worker recomputes from the stored attempts.
"""

from __future__ import annotations

import asyncio
import base64
import json
import random
from typing import Annotated, Any

from pydantic import Field

from service.http.deps import Runtime, run_jobs
from service.http.edge import decode
from service.errors import ItemError, from_sim_error, item_error
from service.http.routes.common import run_items
from service.http.schemas.feedback import MAX_ATTEMPTS, AttemptIn, EpisodeOptionsIn
from service.http.schemas.requests import Name, TaskId
from service.sessions import Episode, EpisodeSpec, SessionError, SessionStore
from service.http.strict import validate
from service.work import RenderJob

# K when a reset names none: the paper's middle Pass@k (k in {1, 3, 5}), as vaora-client's TRL episodes.
DEFAULT_MAX_ATTEMPTS = 3
OPTION_FIELDS = tuple(EpisodeOptionsIn.model_fields)  # passed on to /feedback as they are


class EpisodeIn(EpisodeOptionsIn):
    """How to start an episode: a named task, or a random one of `split` (all tasks when None)."""

    env: Name = "phyre"
    task_id: TaskId | None = None
    split: Name | None = None
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] | None = None
    episode_id: Annotated[str, Field(min_length=1, max_length=255)] | None = None
    resume: bool = False
    max_attempts: Annotated[int, Field(ge=1, le=MAX_ATTEMPTS)] = DEFAULT_MAX_ATTEMPTS
    tool: Name | None = None


def _raise(error: ItemError) -> None:
    raise SessionError(error)


def served_env(runtime: Runtime, name: str) -> Any:
    """A preloaded environment (VAORA_ENVS), or SessionError `unknown_env`."""
    env = runtime.envs.get(name)
    if env is None and not runtime.envs and runtime.load_error is None:  # the lifespan is still loading
        _raise(item_error("not_ready", "env", "env: the tasks are still loading; retry shortly (GET /readyz)"))
    if env is None:
        known = ", ".join(runtime.envs) or "none"
        _raise(item_error("unknown_env", "env", f"env: {name[:64]!r} is not served (VAORA_ENVS: {known})"))
    return env


def sim_call(fn: Any, *args: Any) -> Any:
    """`fn(*args)`, a `sim` error raised as a SessionError (unknown task, split, tool...)."""
    from sim.errors import SimError

    try:
        return fn(*args)
    except SimError as exc:
        raise SessionError(from_sim_error(exc)) from None


def _pick_task(env: Any, item: EpisodeIn) -> str:
    if item.task_id is not None:
        if item.split is not None:
            _raise(item_error("invalid", "split", "split: give task_id or split, not both"))
        sim_call(env.scene, item.task_id)  # an unknown task is a 404 now, not at the first attempt
        return item.task_id
    if item.split is not None and item.split not in env.splits():
        _raise(item_error("unknown_split", "split", f"split: unknown {item.split!r}; known: "
                          f"{', '.join(env.splits())}"))
    ids = sim_call(env.task_ids, item.split)
    return random.Random(item.seed).choice(ids)  # seed None: fresh entropy


def _feedback_body(spec: EpisodeSpec, attempts: list[dict[str, Any]]) -> bytes:
    return json.dumps({"env": spec.env, "task_id": spec.task_id, "attempts": attempts, **spec.options}).encode()


def _at_action(error: ItemError, turn: int) -> ItemError:
    """A `/feedback` error about attempt `turn` renamed to the step's `action` field."""
    prefix = f"attempts.{turn}"
    if error.field == prefix or error.field.startswith(prefix + "."):
        field = "action" + error.field[len(prefix):]
        return ItemError(error.code, field, error.message.replace(prefix, field))
    return error


async def start(runtime: Runtime, store: SessionStore, params: Any) -> Episode:
    """A new stored episode (or the stored one, with `resume`), its prompt and initial image.

    Raises:
        SessionError: a bad field (named), an unknown env/task/split, the store full.
    """
    item = validate(EpisodeIn, params)
    if isinstance(item, ItemError):
        _raise(item)
    if item.resume:
        if item.episode_id is None:
            _raise(item_error("invalid", "episode_id", "episode_id: resume needs the id of an open episode"))
        return store.get(item.episode_id)
    env = served_env(runtime, item.env)
    task_id = _pick_task(env, item)
    options = item.model_dump(include=set(OPTION_FIELDS), exclude_none=True)
    spec = EpisodeSpec(item.env, task_id, item.max_attempts, options, item.tool)
    # The options are checked now as /feedback checks them (an expert that does not cover the env...).
    probe = decode("feedback", _feedback_body(spec, [{"completion": ""}]), runtime.limits)
    error = probe if isinstance(probe, ItemError) else next(
        (e for e in probe.entries if isinstance(e, ItemError)), None)
    if error is not None:  # named as the reset's field: `attempts.0.expert` is `expert`
        _raise(ItemError(error.code, error.field.removeprefix("attempts.0."), error.message))
    episode_id = store.new_id(item.episode_id)
    prompt = sim_call(env.prompt, task_id, item.tool)
    (png,) = await run_jobs(runtime, [RenderJob(item.env, task_id, "png")])
    if isinstance(png, ItemError):
        _raise(png)
    image = base64.b64encode(png.value).decode("ascii")
    episode = Episode(episode_id, spec, prompt, image)
    store.add(episode)
    return episode


async def attempt(
    runtime: Runtime, store: SessionStore, episode_id: str, action: Any, timeout_s: float | None = None
) -> Episode:
    """The episode after one more attempt (`{"completion": ...}` or `{"action": [...], ...}`).

    Raises:
        SessionError: a bad action (field `action...`), an unknown/busy/ended episode, a pool error
            (`worker_crashed`, `item_timeout`, `queue_full`: retryable, the attempt is not recorded).
    """
    given = validate(AttemptIn, action, ("action",))
    if isinstance(given, ItemError):
        _raise(given)
    turn = given.model_dump(exclude_none=True)
    episode = store.begin(episode_id)
    try:
        if episode.done:
            how = "solved" if episode.solved else "unsolved"
            _raise(item_error("episode_done", "episode_id", f"episode_id: {episode_id[:64]!r} ended after "
                              f"{len(episode.attempts)} attempts ({how}); reset for a new one"))
        decoded = decode("feedback", _feedback_body(episode.spec, [*episode.attempts, turn]), runtime.limits)
        if isinstance(decoded, ItemError):
            _raise(decoded)
        run = run_items(runtime, decoded, lambda job: (job.env, job.task_id))
        try:
            (result,) = await (run if timeout_s is None else asyncio.wait_for(run, timeout_s))
        except TimeoutError:
            _raise(item_error("item_timeout", "timeout_s", f"timeout_s: no answer within {timeout_s:g} s; "
                              "the attempt is not recorded"))
        if isinstance(result, ItemError):
            _raise(_at_action(result, len(episode.attempts)))
        episode = episode.with_attempt(turn, result.data)
    except BaseException:
        store.abort(episode_id)
        raise
    store.finish(episode)
    return episode


def episode_reward(episode: Episode) -> float | None:
    """The episode reward so far (`/feedback`'s `episode.score`), None before an attempt or when an
    attempt is a bare action (no completion, so nothing to score)."""
    scored = (episode.last or {}).get("episode")
    return None if scored is None else float(scored["score"])


def state(episode: Episode) -> dict[str, Any]:
    """The episode so far: task, settings, attempts, the last answer's rewards, done."""
    last = episode.last or {}
    return {
        "episode_id": episode.id, "step_count": len(episode.attempts), "env": episode.spec.env,
        "task_id": episode.spec.task_id, "max_attempts": episode.spec.max_attempts,
        "options": episode.spec.options, "prompt": episode.prompt, "attempts": list(episode.attempts),
        "done": episode.done, "solved": episode.solved, "reward": episode_reward(episode),
        "episode": last.get("episode"), "last_reward": last.get("reward"), "last_status": last.get("status"),
    }
