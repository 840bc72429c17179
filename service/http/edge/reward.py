"""The edge of `POST /reward`: each item becomes its RewardJob (limits, config, preset, expert, split)."""

from __future__ import annotations

from typing import Any

from service.errors import ItemError, item_error
from service.http.edge.types import Decoded, Limits, read_jobs
from service.http.schemas import RewardItemIn
from service.http.strict import field_path
from service.registry import experts
from service.registry.experts import FALLBACK, OUTCOME
from service.registry.splits import checkpoint_of
from service.work.jobs import ExpertChoice, RewardJob


def read_reward(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/reward`: one item or a batch; each item becomes its RewardJob or its error."""
    return read_jobs(body, limits, RewardItemIn, reward_job)


def reward_job(item: RewardItemIn, limits: Limits, prefix: tuple[Any, ...] = ()) -> RewardJob | ItemError:
    """Every decision about a reward item: limits, config, preset, outcome, expert and split."""
    from service.vaora import DEFAULT_CONFIG, RewardConfig

    if len(item.completion) > limits.max_completion_chars:
        where = field_path(prefix, "completion")
        return item_error("completion_too_long", where, f"{where}: {len(item.completion)} characters, "
                          f"limit {limits.max_completion_chars} (VAORA_MAX_COMPLETION_CHARS)")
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

    An item of an env the default expert does not cover is gated by `FALLBACK` (the simulator); one that
    names such an expert is refused.
    """
    if item.expert is None and item.outcome is not None:
        return ExpertChoice(OUTCOME)
    name = item.expert or limits.expert
    kind = experts.get(name)
    if not kind.covers(env):
        if item.expert is None:
            return choice_of(FALLBACK, None, limits)
        where = field_path(prefix, "expert")
        return item_error("expert_unsupported", where, f"{where}: expert {name!r} covers "
                          f"{', '.join(kind.envs or ())} only, not env {env[:64]!r}; use expert 'sim' or 'none'")
    if kind.model is not None and task_id is None:
        where = field_path(prefix, "outcome", "task_id")
        return item_error("bad_outcome", where, f"{where}: needed to ask expert {name!r}")
    return choice_of(name, item.expert_split, limits)


def choice_of(name: str, split: str | None, limits: Limits) -> ExpertChoice:
    """The ExpertChoice of a registered expert: its split (a side of a paper split, `cross1-test`, names
    its split) and its settings' values."""
    kind = experts.get(name)
    return ExpertChoice(
        name,
        split=checkpoint_of(split or limits.expert_split) if kind.learned else None,
        options=tuple((setting, getattr(limits, setting)) for setting in kind.settings),
    )


def rollouts_per_action(name: str, limits: Limits) -> tuple[int, str]:
    """Rollouts an expert runs per scored action, and the setting that says so (0, "" for none)."""
    setting = experts.get(name).rollouts
    return (0, "") if setting is None else (getattr(limits, setting), f"VAORA_{setting.upper()}")
