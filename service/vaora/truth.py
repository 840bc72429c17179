"""The ground truth of one Outcome as the scorer reads it: clipped to what a claim can say, names resolved."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from service.vaora.config import IMAGE_EXTENT, TRUE_VALUE_MAX, TRUE_VALUE_MIN
from service.vaora.frozen import maker
from sim.labels import relative_label, scene_label
from sim.outcome import Outcome, SimulationStatus

_ROTATION_SPELLINGS = {"COUNTERCLOCKWISE": "COUNTER-CLOCKWISE", "ANTICLOCKWISE": "COUNTER-CLOCKWISE"}


@dataclass(frozen=True, slots=True)
class TrueObject:
    """A scene object as a scene line can state it: centre and size clipped into [0, 255].

    Attributes:
        name: the normalised name.
        x, y, size: the centre and size a line can state (clipped into [0, 255]).
        label: the scene label of the real centre.
        bbox: the real bbox (placement reads it).
        cx, cy: the real centre, unclipped (a placement reference is chosen by it).
        group: the index of the first object a line cannot tell this one from (same name and the
            same stated centre and size: coincident identical objects); its own index when it is
            the first, or when it is not visible (`visible` False: it takes part in nothing).
        visible: some of its bbox lies in the 256x256 picture.
    """

    name: str
    x: float
    y: float
    size: float
    label: str
    bbox: tuple[float, float, float, float]
    cx: float = 0.0
    cy: float = 0.0
    group: int = 0
    visible: bool = True


@dataclass(frozen=True, slots=True)
class TrueEvent:
    """An event as a causal line can state it: contact point clipped into [0, 255]^2.

    Attributes:
        templates: the template families true of it (`sim.claims`).
        directions: the directions a Collision line may name.
        rotation: CLOCKWISE / COUNTER-CLOCKWISE or None.
    """

    subject: str
    target: str
    point: tuple[float, float]
    templates: tuple[str, ...]
    directions: tuple[str, ...]
    rotation: str | None


@dataclass(frozen=True, slots=True)
class Truth:
    """Everything the three scores compare against, read once per outcome.

    Attributes:
        objects: the scene objects, in the outcome's order (`Verdict.match` indexes them).
        by_name: under each normalised name, the indices of the distinct visible objects (the first
            of each coincident group; `TrueObject.group`).
        copies: for each distinct object with coincident copies, the indices of its copies.
        events: the outcome's events, in order.
        action: the executed action's centre, or None when nothing was executed (no action, INVALID).
    """

    objects: tuple[TrueObject, ...]
    by_name: dict[str, tuple[int, ...]]
    events: tuple[TrueEvent, ...]
    action: tuple[float, float] | None
    copies: dict[int, tuple[int, ...]] = field(default_factory=dict)

    def reference(self, name: str) -> int | None:
        """The one object a placement's reference `name` means: of the visible objects with that name,
        the one whose real centre is nearest the executed action's centre (ties: the first). None if
        no visible object has that name."""
        candidates = self.by_name.get(name)
        if not candidates:
            return None
        if len(candidates) == 1 or self.action is None:
            return candidates[0]
        ax, ay = self.action
        return min(candidates, key=lambda j: math.hypot(self.objects[j].cx - ax, self.objects[j].cy - ay))

    def placement_label(self, reference: int | None) -> str | None:
        """The true label of the action's centre: on the scene grid (reference None) or around an object."""
        if self.action is None:
            return None
        if reference is None:
            return scene_label(*self.action)
        return relative_label(*self.action, self.objects[reference].bbox)


_true_object, _true_event = maker(TrueObject), maker(TrueEvent)


def clip(value: float) -> float:
    """A true value as a claim can state it: clipped into [0, 255], the prompt's "integers in range 0-255"."""
    return TRUE_VALUE_MIN if value < TRUE_VALUE_MIN else (TRUE_VALUE_MAX if value > TRUE_VALUE_MAX else value)


def on_screen(bbox: tuple[float, float, float, float]) -> bool:
    """Some of the bbox lies in the picture [0, 256]^2 (a caller's outcome may hold bodies outside it)."""
    x0, y0, x1, y1 = bbox
    return x1 >= 0.0 and y1 >= 0.0 and x0 <= IMAGE_EXTENT and y0 <= IMAGE_EXTENT


def norm_name(name: str) -> str:
    """Upper case, words joined by one space; `-` and `_` count as spaces (as the grammar reads names)."""
    upper = name.upper()
    if "-" in upper or "_" in upper or "  " in upper or upper != upper.strip():
        return " ".join(upper.replace("-", " ").replace("_", " ").split())
    return upper


def index_objects(objects: Sequence[TrueObject]) -> tuple[dict[str, tuple[int, ...]], dict[int, tuple[int, ...]]]:
    """(by_name, copies) of a list of true objects, as `Truth` holds them: the distinct visible objects
    under each name, and the coincident copies of each (by `TrueObject.group`)."""
    by_name: dict[str, list[int]] = {}
    copies: dict[int, list[int]] = {}
    for k, o in enumerate(objects):
        if not o.visible:
            continue
        if o.group == k:
            by_name.setdefault(o.name, []).append(k)
        else:
            copies.setdefault(o.group, []).append(k)
    return {k: tuple(v) for k, v in by_name.items()}, {k: tuple(v) for k, v in copies.items()}


def truth_of(outcome: Outcome) -> Truth:
    """The Truth of an outcome, read once per Outcome object and kept with it (`Outcome.derived`).

    An Outcome is frozen; one whose objects or events are not tuples (a caller's, built by hand from
    lists) could still change, so its truth is read afresh each time.

    Raises:
        ValueError: a coordinate of an object, event or the action is not finite (every time).
    """
    truth = outcome.derived
    if type(truth) is Truth:
        return truth
    truth = read_truth(outcome)
    if type(outcome.objects) is tuple and type(outcome.events) is tuple:
        object.__setattr__(outcome, "derived", truth)
    return truth


NON_FINITE = "outcome holds a non-finite coordinate; objects, events and action must be finite"


def read_truth(outcome: Outcome) -> Truth:
    """The Truth of an outcome, read from it (`truth_of` reads it once per outcome).

    Raises:
        ValueError: a coordinate of an object, event or the action is not finite.
    """
    total = 0.0
    objects = []
    by_name: dict[str, list[int]] = {}
    firsts: dict[tuple[str, float, float, float], int] = {}  # what a line states -> first such object
    copies: dict[int, list[int]] = {}
    for k, o in enumerate(outcome.objects):
        x0, y0, x1, y1 = o.bbox
        total += o.x + o.y + o.size + x0 + y0 + x1 + y1
        if not math.isfinite(total):  # before the labels, which cannot place a non-finite point
            raise ValueError(NON_FINITE)
        name = norm_name(o.name)
        x, y, size = clip(o.x), clip(o.y), clip(o.size)
        visible = on_screen(o.bbox)
        group = firsts.setdefault((name, x, y, size), k) if visible else k
        objects.append(_true_object(name, x, y, size, scene_label(o.x, o.y), o.bbox, o.x, o.y, group, visible))
        if not visible:
            continue
        if group == k:
            by_name.setdefault(name, []).append(k)
        else:
            copies.setdefault(group, []).append(k)
    events = []
    for e in outcome.events:
        total += e.point[0] + e.point[1]
        families, dirs = e.truth(outcome.env)
        rotation = None if e.rotation is None else e.rotation.strip().upper()
        events.append(_true_event(e.subject.upper(), norm_name(e.target), (clip(e.point[0]), clip(e.point[1])),
                                families, dirs, _ROTATION_SPELLINGS.get(rotation, rotation)))  # type: ignore[arg-type]
    action = outcome.action
    if action is not None:
        total += action.x + action.y
    if not math.isfinite(total):
        raise ValueError(NON_FINITE)
    executed = action is not None and outcome.status is not SimulationStatus.INVALID
    return Truth(tuple(objects), {k: tuple(v) for k, v in by_name.items()}, tuple(events),
                 (action.x, action.y) if executed else None,  # type: ignore[union-attr]
                 {k: tuple(v) for k, v in copies.items()})
