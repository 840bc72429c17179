"""Which action space an answer read, and the hint when an out-of-range action fits the other one.

PHYRE takes `normalized` ([0, 1]^3, PHYRE's own) or `pixel` (the prompt's [x, y, r] on the 256x256 image);
a caller who sends pixels to a route that defaults to normalized (or the reverse) gets INVALID
`out_of_range`. Every route that reads an action says in its answer which space it read
(`action_space`), and such an answer carries `action_space_hint` naming the space the numbers fit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from sim.phyre.actions import MAX_RADIUS, MIN_RADIUS

# The range of each space in words (feedback text, hints) and as per-component bounds.
RANGES: dict[tuple[str, str], tuple[str, tuple[tuple[float, float], ...]]] = {
    ("phyre", "normalized"): ("x, y, r in [0, 1]", ((0.0, 1.0),) * 3),
    ("phyre", "pixel"): (
        f"x, y in [0, 255] (pixels of the 256x256 image, y = 0 at the top), r in [{MIN_RADIUS}, {MAX_RADIUS}]",
        ((0.0, 255.0), (0.0, 255.0), (float(MIN_RADIUS), float(MAX_RADIUS))),
    ),
}


def range_text(env: str, space: str) -> str | None:
    """The allowed range of `space` in words, or None where a space has no box (Virtual Tools)."""
    entry = RANGES.get((env, space))
    return None if entry is None else entry[0]


def in_range(env: str, space: str, action: Sequence[float]) -> bool | None:
    """True/False when `space` has a box and `action` is (not) inside it; None when it has none."""
    entry = RANGES.get((env, space))
    if entry is None:
        return None
    bounds = entry[1]
    try:
        values = [float(v) for v in action]
    except (TypeError, ValueError):
        return False
    return len(values) == len(bounds) and all(
        math.isfinite(v) and low <= v <= high for v, (low, high) in zip(values, bounds, strict=True)
    )


def other_space_hint(env: str, space: str, action: Sequence[float]) -> str | None:
    """For an action outside `space` that is inside another space of `env`: a hint naming that space."""
    if in_range(env, space, action) is not False:
        return None
    for (name, other), (words, _) in RANGES.items():
        if name == env and other != space and in_range(env, other, action):
            return (
                f"{list(action)} is out of range as {space} ({range_text(env, space)}) but in range as {other} "
                f"({words}): did you mean \"action_space\": \"{other}\"?"
            )
    return None
