"""The edge: a request body becomes typed jobs here, once (env, expert, split, preset, action space).

`decode(kind, raw, limits)` reads and prices a body (`service.http.edge.cost`); it is pure and
picklable: the app runs it inline for small bodies and in a decoder process for large ones
(`service.http.decoder`), so a 15 MB body never holds the event loop.
"""

from __future__ import annotations

import json

from service.errors import ItemError, item_error
from service.http.edge import dqn, feedback, get_reward, reward, simulate
from service.http.edge.cost import priced
from service.http.edge.types import Decoded, Limits


def decode(kind: str, raw: bytes, limits: Limits) -> Decoded | ItemError:
    """Parse a body (JSON, no NaN/Infinity) and read it as the `kind` route's request."""
    try:
        body = json.loads(raw, parse_constant=_reject_constant)
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        return item_error("invalid_json", "body", f"body is not valid JSON: {exc}")
    try:
        decoded = _READERS[kind](body, limits)
    except RecursionError:  # a reader that walks a nested value (pydantic, an embedded JSON string)
        return item_error("invalid", "body", "body: nested too deeply")
    return decoded if isinstance(decoded, ItemError) else priced(decoded, limits)


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not valid JSON (use a finite number)")

_READERS = {"simulate": simulate.read_simulate, "reward": reward.read_reward, "dqn": dqn.read_dqn,
            "get_reward": get_reward.read_get_reward, "feedback": feedback.read_feedback}
