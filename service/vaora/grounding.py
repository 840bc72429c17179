"""r_G (paper eq. 3): scene lines against the scene's true objects, callable with a plain list of them."""

from __future__ import annotations

import math
from collections.abc import Sequence

from service.vaora.assign import min_cost_assignment
from service.vaora.breakdown import COINCIDENT, DUPLICATE, MATCHED, NONEXISTENT, Verdict
from service.vaora.config import (
    DEFAULT_CONFIG,
    GROUNDING_NORM,
    SCENE_VALUE_MAX,
    SCENE_VALUE_MIN,
    STRICT_GROUNDING_SCALE,
    RewardConfig,
)
from service.vaora.frozen import maker
from service.vaora.grammar import SceneClaim
from service.vaora.labels import soft
from service.vaora.parse import Line
from service.vaora.rules import bad_lines, weighted
from service.vaora.truth import TrueObject, index_objects

_verdict = maker(Verdict)


def grounding_score(
    lines: Sequence[Line[SceneClaim]], objects: Sequence[TrueObject], config: RewardConfig = DEFAULT_CONFIG,
    strict: bool = False,
) -> tuple[float, tuple[Verdict, ...]]:
    """r_G of scene lines against a plain list of true objects (any environment's scene lines).

    `TrueObject.group` and `visible` say which objects are coincident copies and which are not
    shown; `truth.index_objects` builds the same index `Truth` holds. Returns (r_G, verdicts).
    """
    by_name, copies = index_objects(objects)
    return scene_score(lines, objects, by_name, copies, config, 0, strict)


def scene_score(
    lines: Sequence[Line[SceneClaim]], objects: Sequence[TrueObject], by_name: dict[str, tuple[int, ...]],
    copies_of: dict[int, tuple[int, ...]], config: RewardConfig = DEFAULT_CONFIG, copies: int = 0,
    strict: bool = False,
) -> tuple[float, tuple[Verdict, ...]]:
    """r_G (paper eq. 3): r_G = max(0, min(1, w_g * sum_i s_i) - w_g p_g * n_bad); range [0, 1].

    s_i = 1/2 soft(label_i, scene_label(x, y))
          + 1/2 max(0, 1 - ||(x_i - x, y_i - y, d_i - size)|| / (256 sqrt 3))
    for a line matched to a scene object of its name, true values clipped into [0, 255]. Among
    same-named objects the first k lines of the name (k = number of such distinct objects) are
    assigned with the least total (x, y, size) distance. Bad lines: the common ones (`bad_lines`: no
    line limit, a number outside [0, 256], a repeated line), `nonexistent` (name not in the scene),
    `duplicate` (more lines of a name than objects of it). A repeat of the line matched to an object
    with coincident copies is `coincident` (neither scored nor bad), once per copy.
    Strict: s_i = soft(label_i, true label) * exp(-distance / STRICT_GROUNDING_SCALE) and
    r_G = max(0, min(1, sum_i s_i / n_objects) - w_g p_g * n_bad).
    """
    reasons = bad_lines(lines, None, _scene_in_range, lambda c: c)
    verdicts: list[Verdict | None] = []
    taken: dict[str, int] = {}  # eligible lines so far, per name
    shared: dict[str, list[int]] = {}  # eligible lines of names that several objects share
    repeats: list[int] = []  # lines repeating an earlier line word for word
    first: dict[SceneClaim, int] = {}
    for k, line in enumerate(lines):
        claim, reason = line.claim, reasons[k]
        if reason is DUPLICATE and copies_of:
            repeats.append(k)
            verdicts.append(None)
            continue
        columns = None if claim is None else by_name.get(claim.name)
        if reason is None and columns is None:
            reason = NONEXISTENT
        elif reason is None and taken.get(claim.name, 0) >= len(columns):  # type: ignore[union-attr, arg-type]
            reason = DUPLICATE
        if reason is not None:
            verdicts.append(_verdict(line.index, line.text, reason, 0.0, None))
            continue
        if copies_of:
            first.setdefault(claim, k)  # type: ignore[arg-type]
        taken[claim.name] = taken.get(claim.name, 0) + 1  # type: ignore[union-attr]
        if len(columns) == 1:  # type: ignore[arg-type]
            j = columns[0]  # type: ignore[index]
            verdicts.append(_scene_verdict(line, objects[j], j, strict))
        else:
            shared.setdefault(claim.name, []).append(k)  # type: ignore[union-attr]
            verdicts.append(None)
    for name, rows in shared.items():
        columns = by_name[name]
        distances = [[_scene_distance(lines[k].claim, objects[j]) for j in columns]  # type: ignore[arg-type]
                     for k in rows]
        for row, col in enumerate(min_cost_assignment(distances)):
            verdicts[rows[row]] = _scene_verdict(lines[rows[row]], objects[columns[col]], columns[col], strict)
    if repeats:
        spare = {j: list(c) for j, c in copies_of.items()}
        for k in repeats:
            k0 = first.get(lines[k].claim)  # type: ignore[arg-type]
            match = None if k0 is None else verdicts[k0].match  # type: ignore[union-attr]
            left = spare.get(match) if match is not None else None  # type: ignore[arg-type]
            if left:
                verdicts[k] = _verdict(lines[k].index, lines[k].text, COINCIDENT, 0.0, left.pop(0))
            else:
                verdicts[k] = _verdict(lines[k].index, lines[k].text, DUPLICATE, 0.0, None)
    cost = config.w_grounding * config.p_grounding
    if strict:
        n = sum(len(v) for v in by_name.values())
        return weighted(verdicts, 1.0 / n if n else 0.0, cost, copies, "scene_answer")
    return weighted(verdicts, config.w_grounding, cost, copies, "scene_answer")


def _scene_in_range(c: SceneClaim) -> bool:
    return (SCENE_VALUE_MIN <= c.x <= SCENE_VALUE_MAX and SCENE_VALUE_MIN <= c.y <= SCENE_VALUE_MAX
            and SCENE_VALUE_MIN <= c.size <= SCENE_VALUE_MAX)


def _scene_verdict(line: Line[SceneClaim], obj: TrueObject, j: int, strict: bool = False) -> Verdict:
    """A matched scene line: s = 1/2 soft(label, scene label) + 1/2 max(0, 1 - distance / (256 sqrt 3));
    strict: s = soft(label, scene label) * exp(-distance / STRICT_GROUNDING_SCALE)."""
    label = soft(line.claim.label, obj.label)  # type: ignore[union-attr]
    distance = _scene_distance(line.claim, obj)  # type: ignore[arg-type]
    if strict:
        return _verdict(line.index, line.text, MATCHED, label * math.exp(-distance / STRICT_GROUNDING_SCALE), j)
    return _verdict(line.index, line.text, MATCHED, 0.5 * label + 0.5 * max(0.0, 1.0 - distance / GROUNDING_NORM), j)


def _scene_distance(claim: SceneClaim, obj: TrueObject) -> float:
    return math.sqrt((claim.x - obj.x) ** 2 + (claim.y - obj.y) ** 2 + (claim.size - obj.size) ** 2)


