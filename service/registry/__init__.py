"""One registry per kind of choice a request or a setting makes, each read by everything that lists it.

- experts: `service.registry.experts.EXPERTS` (name -> what it needs, what it costs, its settings);
- expert splits: `service.registry.splits` (the shipped learned checkpoints and the sides that name them);
- reward presets: `service.vaora.presets.PRESETS` (the pure reward functions own them);
- environments: `sim.registry.ENVIRONMENTS` (the simulators own them).

`catalog()` is the one published view of them (`GET /limits`, `/viewer/config.json`), so a client learns
the names from the server instead of typing them again.
"""

from __future__ import annotations

from typing import Any

import sim
from service.registry.experts import EXPERTS
from service.registry.splits import EXPERT_SPLITS, SPLIT_NAMES
from service.vaora.presets import DEFAULT_PRESET, REWARD_PRESETS


def catalog() -> dict[str, Any]:
    """Every registered choice, as JSON: experts (with their envs, split, cost setting), splits, presets, envs."""
    return {
        "experts": {kind.name: kind.describe() for kind in EXPERTS.values()},
        "expert_splits": list(EXPERT_SPLITS),
        "expert_split_names": list(SPLIT_NAMES),
        "presets": list(REWARD_PRESETS),
        "default_preset": DEFAULT_PRESET,
        "envs": list(sim.names()),
    }
