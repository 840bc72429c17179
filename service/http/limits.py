"""Every limit a request is held to, each one constant: the fixed bounds of a caller's numbers, and
`Limits`, the settings' limits as the edge reads them (also the body of `GET /limits`, whose response
model is derived from it: `service.http.schemas.responses.LimitsOut`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

# A caller's numbers are image pixels (256 x 256), normalised [0, 1] or Virtual Tools world units
# (600 x 600): a million is far outside every scene and far inside what float arithmetic squares safely
# (a distance of 1e200 overflows).
MAX_MAGNITUDE = 1e6
MAX_ACTION_VALUES = 8  # an action is [x, y, r] (PHYRE) or [x, y] (Virtual Tools); more is an error
MAX_OUTCOME_OBJECTS = 256
# Claims are matched to same-named objects by a min-cost assignment (O(n^2 m)): PHYRE's most crowded
# official scene, 00013:015, has 45 BLACK BALLs; 64 leaves room without letting one item cost seconds.
MAX_OBJECTS_PER_NAME = 64
MAX_OUTCOME_EVENTS = 64

# The MC and hybrid experts run K rollouts per action (~3 ms each): 4096 rollouts ~ 12 s of one core,
# inside the default 30 s item deadline.
MAX_MC_ROLLOUTS = 4096
# Every request is priced in rollouts (service.http.edge.cost): a GRPO step of 4,096 completions with the
# learned expert is 4,096; twice that is ~25 s of one core at ~3 ms per rollout.
MAX_ROLLOUTS_PER_REQUEST = 8192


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
    max_rollouts_per_request: int = MAX_ROLLOUTS_PER_REQUEST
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
