"""The edge: a request body becomes typed jobs here, once (env, expert, split, preset, action space).

`decode(kind, raw, limits)` is pure and picklable: the app runs it inline for small bodies and in a
decoder process for large ones (`service.decoder`), so a 15 MB body never holds the event loop.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from service.errors import ItemError, item_error
from service.schemas import (
    MAX_ACTION_VALUES,
    MAX_MAGNITUDE,
    MAX_OBJECTS_PER_NAME,
    MAX_OUTCOME_EVENTS,
    MAX_OUTCOME_OBJECTS,
    DqnIn,
    GetRewardIn,
    RewardItemIn,
    SimulateItemIn,
)
from service.strict import batch_items, field_path, validate
from service.vaora.presets import REWARD_PRESETS
from service.work.craft import CRAFT_ENV, craft_reward_job
from service.work.jobs import (
    EXPERT_ENVS,
    HYBRID,
    LEARNED,
    MODEL_EXPERTS,
    MONTE_CARLO,
    OUTCOME,
    DqnJob,
    ExpertChoice,
    RenderJob,
    RewardJob,
    SimulateJob,
)

# The MC and hybrid experts run K rollouts per action (~3 ms each): 4096 rollouts ~ 12 s of one core,
# inside the default 30 s item deadline.
MAX_MC_ROLLOUTS = 4096
DQN_ACTION_SPACE = "normalized"  # PHYRE's first action space (sim.phyre), the expert's own


@dataclass(frozen=True, slots=True)
class Limits:
    """What the edge needs of the settings; also the body of `GET /limits`."""

    max_body_bytes: int
    max_batch_items: int
    max_completion_chars: int
    max_dqn_actions: int
    queue_limit: int
    item_timeout_s: float
    chunk_items: int
    expert: str
    expert_split: str
    reward: str
    mc_k: int
    mc_sigma: float
    hybrid_k: int
    hybrid_prior: float
    max_mc_rollouts: int = MAX_MC_ROLLOUTS
    max_action_values: int = MAX_ACTION_VALUES
    max_outcome_objects: int = MAX_OUTCOME_OBJECTS
    max_objects_per_name: int = MAX_OBJECTS_PER_NAME
    max_outcome_events: int = MAX_OUTCOME_EVENTS
    max_magnitude: float = MAX_MAGNITUDE

    @classmethod
    def of(cls, settings: Any) -> Limits:
        """The limits of a `service.settings.Settings`."""
        names = [name for name in cls.__dataclass_fields__ if hasattr(settings, name)]
        return cls(**{name: getattr(settings, name) for name in names})

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, keys named as the settings."""
        return asdict(self)


@dataclass(frozen=True, slots=True)
class Decoded:
    """A request as jobs: one job or ItemError per item, in order; `image` for a GIF answer."""

    batch: bool
    entries: tuple[Any, ...]
    image: bool = False
    path: str = "items"  # where item i sits in the body: `items.i` (`labels.i` for /get_reward)


def decode(kind: str, raw: bytes, limits: Limits) -> Decoded | ItemError:
    """Parse a body (JSON, no NaN/Infinity) and read it as the `kind` route's request."""
    try:
        body = json.loads(raw, parse_constant=_reject_constant)
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        return item_error("invalid_json", "body", f"body is not valid JSON: {exc}")
    return _READERS[kind](body, limits)


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not valid JSON (use a finite number)")


def _items(body: Any, model: type, limits: Limits) -> tuple[bool, list[Any]] | ItemError:
    """(batch?, one validated model or ItemError per item); a request-level error as an ItemError."""
    if isinstance(body, dict) and "items" in body:
        raw = batch_items(body, model)
        if isinstance(raw, ItemError):
            return raw
        if len(raw) > limits.max_batch_items:
            return item_error(
                "limit_exceeded", "items",
                f"items: {len(raw)} given, limit {limits.max_batch_items} (VAORA_MAX_BATCH_ITEMS)",
            )
        return True, [validate(model, obj, ("items", i)) for i, obj in enumerate(raw)]
    if not isinstance(body, dict):
        return item_error("invalid", "body", 'body: must be a JSON object (one item or {"items": [...]})')
    item = validate(model, body)
    return item if isinstance(item, ItemError) else (False, [item])


def _prefix(batch: bool, i: int) -> tuple[Any, ...]:
    return ("items", i) if batch else ()


# ----------------------------------------------------------------- /simulate
def read_simulate(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/simulate`: one item (a GIF when `render` is `gif`) or a batch of outcomes."""
    read = _items(body, SimulateItemIn, limits)
    if isinstance(read, ItemError):
        return read
    batch, items = read
    if not batch and items[0].render == "gif":
        item = items[0]
        job = RenderJob(item.env, item.task_id, "gif", tuple(item.action), item.action_space, item.tool)
        return Decoded(False, (job,), image=True)
    entries = []
    for i, item in enumerate(items):
        if not isinstance(item, ItemError) and batch and item.render is not None:
            item = item_error("invalid", field_path(("items", i), "render"),
                              "render: a single item only (a batch answers outcomes)")
        entries.append(item if isinstance(item, ItemError) else SimulateJob(
            item.env, item.task_id, tuple(item.action), item.action_space, item.tool))
    return Decoded(batch, tuple(entries))


# ------------------------------------------------------------------- /reward
def read_reward(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/reward`: one item or a batch; each item becomes its RewardJob or its error."""
    return read_jobs(body, limits, RewardItemIn, reward_job)


def read_jobs(
    body: Any, limits: Limits, model: type, to_job: Callable[[Any, Limits, tuple[Any, ...]], Any]
) -> Decoded | ItemError:
    """One item or a batch of `model`; each valid item becomes `to_job(item, limits, its path)`."""
    read = _items(body, model, limits)
    if isinstance(read, ItemError):
        return read
    batch, items = read
    return Decoded(batch, tuple(
        item if isinstance(item, ItemError) else to_job(item, limits, _prefix(batch, i))
        for i, item in enumerate(items)
    ))


def reward_job(item: RewardItemIn, limits: Limits, prefix: tuple[Any, ...] = ()) -> RewardJob | ItemError:
    """Every decision about a reward item: limits, config, preset, outcome, expert and split."""
    from service.vaora import DEFAULT_CONFIG, RewardConfig

    if len(item.completion) > limits.max_completion_chars:
        where = field_path(prefix, "completion")
        return item_error("completion_too_long", where, f"{where}: {len(item.completion)} characters, "
                          f"limit {limits.max_completion_chars} (VAORA_MAX_COMPLETION_CHARS)")
    if (item.env if item.outcome is None else item.outcome.env) == CRAFT_ENV:
        return craft_reward_job(item, prefix)  # no action, no expert: a question's answer (docs/craft.md)
    if item.reward is not None and item.reward not in REWARD_PRESETS:
        where = field_path(prefix, "reward")
        return item_error("bad_reward", where, f"{where}: {item.reward!r} is a craft preset; "
                          f"env {item.env[:64]!r} takes {', '.join(REWARD_PRESETS)}")
    config = DEFAULT_CONFIG
    if item.config is not None:
        overrides = item.config.model_dump(exclude_none=True)
        if overrides.get("max_completion_chars", 0) > limits.max_completion_chars:
            where = field_path(prefix, "config", "max_completion_chars")
            return item_error("bad_config", where, f"{where}: at most {limits.max_completion_chars}")
        fields = {name: getattr(DEFAULT_CONFIG, name) for name in DEFAULT_CONFIG.__dataclass_fields__}
        try:
            config = RewardConfig(**{**fields, **overrides})
        except (TypeError, ValueError) as exc:
            return item_error("bad_config", field_path(prefix, "config"), f"config: {exc}")
    outcome = None if item.outcome is None else item.outcome.to_outcome()
    env = item.env if outcome is None else outcome.env
    task_id = item.task_id if outcome is None else (outcome.task_id or item.task_id)
    choice = _expert_choice(item, env, task_id, limits, prefix)
    if isinstance(choice, ItemError):
        return choice
    return RewardJob(
        completion=item.completion,
        config=config,
        preset=item.reward or limits.reward,
        expert=choice,
        env=env,
        task_id=task_id,
        tool=item.tool,
        outcome=outcome,
        p=item.outcome.p_success if item.outcome is not None and choice.name == OUTCOME else None,
    )


def _expert_choice(
    item: RewardItemIn, env: str, task_id: str | None, limits: Limits, prefix: tuple[Any, ...]
) -> ExpertChoice | ItemError:
    """Who gives p: the named expert, else the caller's outcome, else the server's default.

    The learned, MC and hybrid experts cover `EXPERT_ENVS`; an item of another env that names no expert
    is gated by the simulator (`sim`), one that names them is refused.
    """
    if item.expert is None and item.outcome is not None:
        return ExpertChoice(OUTCOME)
    name = item.expert or limits.expert
    if name in MODEL_EXPERTS and env not in EXPERT_ENVS:
        if item.expert is None:
            return ExpertChoice("sim")
        where = field_path(prefix, "expert")
        return item_error("expert_unsupported", where, f"{where}: expert {name!r} covers "
                          f"{', '.join(EXPERT_ENVS)} only, not env {env[:64]!r}; use expert 'sim' or 'none'")
    if name in MODEL_EXPERTS and task_id is None:
        where = field_path(prefix, "outcome", "task_id")
        return item_error("bad_outcome", where, f"{where}: needed to ask expert {name!r}")
    return choice_of(name, item.expert_split, limits)


def choice_of(name: str, split: str | None, limits: Limits) -> ExpertChoice:
    """The ExpertChoice of an expert name; a side of a paper split (`cross1-test`) names its split."""
    if name == LEARNED:
        return ExpertChoice(LEARNED, split=(split or limits.expert_split).partition("-")[0])
    if name == MONTE_CARLO:
        return ExpertChoice(MONTE_CARLO, k=limits.mc_k, sigma=limits.mc_sigma)
    if name == HYBRID:
        return ExpertChoice(HYBRID, split=(split or limits.expert_split).partition("-")[0], k=limits.hybrid_k,
                            sigma=limits.mc_sigma, prior=limits.hybrid_prior)
    return ExpertChoice(name)


def rollouts_per_action(name: str, limits: Limits) -> tuple[int, str]:
    """Rollouts an expert runs per scored action, and the setting that says so (0, "" for none)."""
    if name == MONTE_CARLO:
        return limits.mc_k, "VAORA_MC_K"
    if name == HYBRID:
        return limits.hybrid_k, "VAORA_HYBRID_K"
    return 0, ""


# ---------------------------------------------------------------------- /dqn
def read_dqn(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/dqn`: one task per call, many actions."""
    if isinstance(body, dict) and "items" in body:
        return item_error("invalid", "items", "items: /dqn takes one task per call; put the candidates in "
                          "`actions`")
    item = validate(DqnIn, body) if isinstance(body, dict) else item_error(
        "invalid", "body", "body: must be a JSON object")
    if isinstance(item, ItemError):
        return item
    if item.env not in EXPERT_ENVS:
        return item_error("expert_unsupported", "env", f"env: expert {item.expert!r} covers "
                          f"{', '.join(EXPERT_ENVS)} only, not {item.env[:64]!r}")
    n = len(item.actions)
    if n > limits.max_dqn_actions:
        return item_error("limit_exceeded", "actions",
                          f"actions: {n} given, limit {limits.max_dqn_actions} (VAORA_MAX_DQN_ACTIONS)")
    k, setting = rollouts_per_action(item.expert, limits)
    if k and n * k > limits.max_mc_rollouts:
        return item_error("limit_exceeded", "actions", f"actions: {n} given, limit "
                          f"{limits.max_mc_rollouts // k} with expert {item.expert!r} ({k} rollouts "
                          f"each, {setting})")
    job = DqnJob(item.env, item.task_id, np.asarray(item.actions, dtype=np.float64),
                 item.action_space or DQN_ACTION_SPACE, choice_of(item.expert, item.expert_split, limits),
                 item.top_k)
    return Decoded(False, (job,))


# ---------------------------------------------------------------- /get_reward
def read_get_reward(body: Any, limits: Limits) -> Decoded | ItemError:
    """OpenRLHF's `{query, prompts, labels}`: one reward item per query, errors at `labels.i`."""
    if not isinstance(body, dict):
        return item_error("invalid", "body", "body: must be a JSON object")
    request = validate(GetRewardIn, body)
    if isinstance(request, ItemError):
        return request
    n = len(request.query)
    for name, values in (("prompts", request.prompts), ("labels", request.labels)):
        if values is not None and len(values) != n:
            return item_error("invalid", name, f"{name}: {len(values)} given for {n} queries")
    if request.labels is None:
        return item_error("invalid", "labels", "labels: required, one task id per query")
    if n > limits.max_batch_items:
        return item_error("limit_exceeded", "query",
                          f"query: {n} given, limit {limits.max_batch_items} (VAORA_MAX_BATCH_ITEMS)")
    entries = []
    for i in range(n):
        prompt = None if request.prompts is None else request.prompts[i]
        query = request.query[i]
        completion = query[len(prompt):] if prompt and query.startswith(prompt) else query
        label = _label(request.labels[i], i)
        if isinstance(label, ItemError):
            entries.append(label)
            continue
        item = validate(RewardItemIn, {**label, "completion": completion}, ("labels", i))
        entries.append(item if isinstance(item, ItemError) else reward_job(item, limits, ("labels", i)))
    return Decoded(True, tuple(entries), path="labels")


def _label(label: Any, i: int) -> dict[str, Any] | ItemError:
    """A label as `{env, task_id, ...}`: a task id, `env/task_id`, or an object (or its JSON)."""
    if isinstance(label, str):
        text = label.strip()
        if not text.startswith("{"):
            env, sep, task = text.partition("/")
            return {"env": env, "task_id": task} if sep else {"task_id": text}
        try:
            label = json.loads(text)
        except ValueError:
            return item_error("invalid", f"labels.{i}", f"labels.{i}: starts with '{{' but is not JSON")
    return label if isinstance(label, dict) else item_error("invalid", f"labels.{i}", f"labels.{i}: a string or "
                                                            f"an object")


def read_feedback(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/feedback`: one episode or a batch (`service.edge_feedback`, which builds on `reward_job`)."""
    from service.edge_feedback import read_feedback as read

    return read(body, limits)


_READERS = {"simulate": read_simulate, "reward": read_reward, "dqn": read_dqn, "get_reward": read_get_reward,
            "feedback": read_feedback}
