"""What a rollout yields, in image pixels (256x256, y down): the ground truth rewards read."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from sim import claims


class _Fields:
    """Pickled as (class, its init fields' values): the dataclass default for frozen slotted classes calls
    `fields()` for every object on both ends, most of what pickling an outcome costs (a worker's outcome
    cache measures each one by its pickle)."""

    __slots__ = ()
    _init: tuple[str, ...] = ()

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return type(self), tuple(getattr(self, name) for name in self._init)


def _pickled_by_fields(cls: type) -> type:
    """Record a dataclass's init fields for `_Fields.__reduce__` (what is not an init field, e.g.
    `Outcome.derived`, is left out, as `dataclasses.replace` leaves it out)."""
    from dataclasses import fields

    cls._init = tuple(f.name for f in fields(cls) if f.init)
    return cls


class SimulationStatus(IntEnum):
    """PHYRE's statuses (`phyre/action_simulator.py:44-51`); stability variants are not used."""

    NOT_SOLVED = -1
    INVALID = 0
    SOLVED = 1

    def is_solved(self) -> bool:
        """True for SOLVED."""
        return self is SimulationStatus.SOLVED

    def is_invalid(self) -> bool:
        """True when the action was rejected and nothing was simulated."""
        return self is SimulationStatus.INVALID


@_pickled_by_fields
@dataclass(frozen=True, slots=True)
class SceneObject(_Fields):
    """An initial-scene object (walls excluded), in image pixels."""

    name: str
    x: float
    y: float
    size: float
    bbox: tuple[float, float, float, float]
    label: str
    index: int | None = None


@_pickled_by_fields
@dataclass(frozen=True, slots=True)
class Action(_Fields):
    """The action object as executed: centre and radius in image pixels (r = 0 for a tool)."""

    x: float
    y: float
    r: float
    tool: str | None = None


@_pickled_by_fields
@dataclass(frozen=True, slots=True)
class Event(_Fields):
    """A collision event.

    `subject` is ACTION (the action object's first collision with a non-wall body) or CHAIN (the
    goal object's first change of motion). `direction` is the dominant axis of the target's motion
    (LEFT/RIGHT/UP/DOWN, image frame; None at rest or for a static target); `rotation` is
    CLOCKWISE/COUNTER-CLOCKWISE as seen in the image, or None. The optional fields say what the
    motion was: `static` (the target never moves), `motion` (image px/s: the target's change of
    velocity over the contact step for ACTION, the goal's velocity for CHAIN), and the claims true
    of it, `templates` and `directions` (`sim.claims`); `truth` derives whichever is missing from
    the others, so an outcome with only the first five fields still scores.
    """

    subject: str
    target: str
    point: tuple[float, float]
    direction: str | None
    rotation: str | None
    target_index: int | None = None
    step: int | None = None
    static: bool | None = None
    motion: tuple[float, float] | None = None
    templates: tuple[str, ...] | None = None
    directions: tuple[str, ...] | None = None

    def truth(self, env: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(true template families, true directions) of this event; derived where not given.

        Without `motion` the true directions are `direction` alone; without `static` PHYRE's colour
        rule decides (`sim.claims.static_by_name`); without `templates` they follow from the rest.
        """
        if self.directions is not None:
            dirs = tuple(d.upper() for d in self.directions)
        elif self.motion is not None:
            dirs = claims.directions(self.motion)
        else:
            dirs = () if self.direction is None else (self.direction.strip().upper(),)
        if self.templates is not None:
            return tuple(t.lower() for t in self.templates), dirs
        static = self.static if self.static is not None else claims.static_by_name(env, self.target)
        turn = None if self.rotation is None else self.rotation.strip().upper()
        return claims.templates(self.subject.upper(), self.target, static, dirs, turn), dirs


@_pickled_by_fields
@dataclass(frozen=True, slots=True)
class Placement(_Fields):
    """Where the action object sits relative to one reference (an object, or WHOLE SCENE)."""

    reference: str
    label: str
    index: int | None = None


@_pickled_by_fields
@dataclass(frozen=True, slots=True)
class Outcome(_Fields):
    """The outcome of one action on one task. `to_dict()` is the JSON form in docs/outcome.md.

    Immutable (frozen, its collections tuples), so what the rewards derive from it is derived once
    and kept in `derived` (`service.vaora.truth.truth_of`); it takes no part in equality, the repr,
    the JSON form or `dataclasses.replace`, which starts a new outcome without it.
    """

    env: str
    objects: tuple[SceneObject, ...]
    action: Action | None = None
    status: SimulationStatus | None = None
    task_id: str | None = None
    invalid_reason: str | None = None
    steps: int = 0
    events: tuple[Event, ...] = ()
    placements: tuple[Placement, ...] = ()
    first_contact_index: int | None = None
    derived: Any = field(default=None, init=False, repr=False, compare=False)

    @property
    def action_status(self) -> str | None:
        """The status name (`SOLVED`, `NOT_SOLVED`, `INVALID`) or None when nothing ran."""
        return None if self.status is None else self.status.name

    def to_dict(self) -> dict[str, Any]:
        """The JSON form."""
        return {
            "env": self.env,
            "task_id": self.task_id,
            "objects": [
                {"name": o.name, "x": o.x, "y": o.y, "size": o.size, "bbox": list(o.bbox),
                 "label": o.label, "index": o.index}
                for o in self.objects
            ],
            "action": None if self.action is None else {
                "x": self.action.x, "y": self.action.y, "r": self.action.r,
                **({"tool": self.action.tool} if self.action.tool else {}),
            },
            "action_status": self.action_status,
            "invalid_reason": self.invalid_reason,
            "steps": self.steps,
            "events": [_event_dict(e, self.env) for e in self.events],
            "placements": [
                {"reference": p.reference, "label": p.label, "index": p.index} for p in self.placements
            ],
            "first_contact_index": self.first_contact_index,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Outcome:
        """Build from the JSON form; optional keys may be missing. Raises KeyError/TypeError/ValueError."""
        action = data.get("action")
        status = data.get("action_status")
        return cls(
            env=str(data.get("env", "phyre")),
            task_id=data.get("task_id"),
            objects=tuple(
                SceneObject(
                    name=str(o["name"]).upper(), x=float(o["x"]), y=float(o["y"]),
                    size=float(o["size"]), bbox=_bbox(o.get("bbox"), o),
                    label=str(o.get("label") or ""), index=o.get("index"),
                )
                for o in data.get("objects") or ()
            ),
            action=None if action is None else Action(
                x=float(action["x"]), y=float(action["y"]), r=float(action.get("r", 0.0)),
                tool=action.get("tool"),
            ),
            status=None if status is None else SimulationStatus[str(status)],
            invalid_reason=data.get("invalid_reason"),
            steps=int(data.get("steps") or 0),
            events=tuple(
                Event(
                    subject=str(e["subject"]).upper(), target=str(e["target"]).upper(),
                    point=(float(e["point"][0]), float(e["point"][1])),
                    direction=e.get("direction"), rotation=e.get("rotation"),
                    target_index=e.get("target_index"), step=e.get("step"),
                    static=None if e.get("static") is None else bool(e["static"]),
                    motion=None if e.get("motion") is None else (float(e["motion"][0]), float(e["motion"][1])),
                    templates=None if e.get("templates") is None else tuple(str(t) for t in e["templates"]),
                    directions=None if e.get("directions") is None else tuple(str(d) for d in e["directions"]),
                )
                for e in data.get("events") or ()
            ),
            placements=tuple(
                Placement(reference=str(p["reference"]), label=str(p["label"]), index=p.get("index"))
                for p in data.get("placements") or ()
            ),
            first_contact_index=data.get("first_contact_index"),
        )


def _event_dict(e: Event, env: str) -> dict[str, Any]:
    """An event's JSON form, with the claims true of it (and their verbs) always listed."""
    families, dirs = e.truth(env)
    return {"subject": e.subject, "target": e.target, "point": list(e.point), "direction": e.direction,
            "rotation": e.rotation, "target_index": e.target_index, "step": e.step, "static": e.static,
            "motion": None if e.motion is None else list(e.motion), "templates": list(families),
            "directions": list(dirs), "verbs": list(claims.verbs(e.subject.upper(), families))}


def _bbox(raw: Any, obj: dict[str, Any]) -> tuple[float, float, float, float]:
    if raw is None:  # a caller's outcome may omit it: a square of the object's size
        half = float(obj["size"]) / 2
        return (float(obj["x"]) - half, float(obj["y"]) - half, float(obj["x"]) + half, float(obj["y"]) + half)
    x0, y0, x1, y1 = (float(v) for v in raw)
    return (x0, y0, x1, y1)

