"""The edge of `POST /dqn`: one task per call, many actions, one DqnJob."""

from __future__ import annotations

from typing import Any

import numpy as np

from service.errors import ItemError, item_error
from service.http.edge.reward import choice_of, rollouts_per_action
from service.http.edge.types import Decoded, Limits
from service.http.schemas import DqnIn
from service.http.strict import validate
from service.registry import experts
from service.work.jobs import DqnJob

DQN_ACTION_SPACE = "normalized"  # PHYRE's first action space (sim.phyre), the expert's own


def read_dqn(body: Any, limits: Limits) -> Decoded | ItemError:
    """`/dqn`: one task per call, many actions."""
    if isinstance(body, dict) and "items" in body:
        return item_error("invalid", "items", "items: /dqn takes one task per call; put the candidates in "
                          "`actions`")
    item = validate(DqnIn, body) if isinstance(body, dict) else item_error(
        "invalid", "body", "body: must be a JSON object")
    if isinstance(item, ItemError):
        return item
    kind = experts.get(item.expert)
    if not kind.covers(item.env):
        return item_error("expert_unsupported", "env", f"env: expert {item.expert!r} covers "
                          f"{', '.join(kind.envs or ())} only, not {item.env[:64]!r}")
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

