"""A simulation record (a `simulations.jsonl` line) as the question engine reads it.

What CRAFT's question engine reads of a simulation (hucvl/craft 85c50b2,
`question_generation/svqa/question_engine.py` and `causal_graph.py`): the event list of the original
run and of each object-removal variation, and the objects at the first and last scene state.
Edges, `enables`/`prevents` and event ids are never read by any program (`docs/craft.md`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


# CRAFT shapes whose Scene kind has another name (sim/craft/scene.py KINDS; walls are WALL).
_NAME_SHAPE = {"static_ball": "circle", "table": "platform", "wall_l": "wall", "wall_r": "wall"}


class RecordError(ValueError):
    """A simulation record lacks something a question needs (named in the message)."""


@dataclass(frozen=True, slots=True)
class Event:
    """One causal-graph node: `Start`, `End`, `Collision`, `StartTouching`, `EndTouching`, `ContainerEndUp`."""

    type: str
    step: int
    objects: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class SceneObject:
    """The object fields a program reads, at one scene state."""

    uid: int
    shape: str
    color: str
    size: str
    body_type: int  # 0 static, 2 dynamic (Box2D b2BodyType)
    velocity: tuple[float, float]


@dataclass(frozen=True, slots=True)
class Record:
    """One simulation: its events, its start and end objects, and each variation's events."""

    video_index: int
    simulation_id: int
    events: tuple[Event, ...]  # sorted by step, ties in emission order
    start: Mapping[int, SceneObject]
    end: Mapping[int, SceneObject]
    start_order: tuple[int, ...]  # uniqueIDs in the start scene's list order
    variations: Mapping[int, tuple[Event, ...]]  # removed uniqueID -> that run's events
    ground: int
    basket: int

    @classmethod
    def from_dict(cls, line: Mapping[str, Any]) -> Record:
        """Read a `simulations.jsonl` line (or a record of the same shape made by our simulator)."""
        try:
            original = line["original"]
            states = sorted(original["scene_states"], key=lambda s: s["step"])
            start_list = states[0]["scene"]["objects"]
            start = {int(o["uniqueID"]): _object(o) for o in start_list}
            end = {int(o["uniqueID"]): _object(o) for o in states[-1]["scene"]["objects"]}
            variations = {
                int(k): _events(v["causal_graph"]) for k, v in (line.get("variations") or {}).items()
            }
            events = _events(original["causal_graph"])
        except (KeyError, TypeError, IndexError) as exc:
            raise RecordError(f"not a CRAFT simulation record: missing {exc}") from exc
        return cls(
            video_index=int(line.get("video_index", 0)),
            simulation_id=int(line.get("simulation_id", 0)),
            events=events,
            start=start,
            end=end,
            start_order=tuple(int(o["uniqueID"]) for o in start_list),
            variations=variations,
            ground=_only(start, "ground"),
            basket=_only(start, "basket"),
        )

    def variation(self, uid: int) -> tuple[Event, ...]:
        """The events of the run without object `uid`."""
        try:
            return self.variations[uid]
        except KeyError:
            raise RecordError(f"record {self.video_index} has no variation without object {uid}") from None

    def names(self) -> dict[int, str]:
        """Each object's name as the Scene gives it (`sim.craft.scene`): `RED CUBE`, `BLACK PLATFORM`."""
        return {u: f"{o.color} {_NAME_SHAPE.get(o.shape, o.shape)}".upper() for u, o in self.start.items()}

    def dynamic(self) -> tuple[SceneObject, ...]:
        """The dynamic objects of the start scene, in list order."""
        return tuple(self.start[u] for u in self.start_order if self.start[u].body_type != 0)


def _object(o: Mapping[str, Any]) -> SceneObject:
    v = o.get("2dLinearVelocity") or (0.0, 0.0)
    return SceneObject(
        uid=int(o["uniqueID"]), shape=str(o["shape"]), color=str(o["color"]), size=str(o["size"]),
        body_type=int(o["bodyType"]), velocity=(float(v[0]), float(v[1])),
    )


def _events(graph: Mapping[str, Any]) -> tuple[Event, ...]:
    nodes = [Event(str(n["type"]), int(n["step"]), tuple(int(x) for x in n.get("objects") or ())) for n in graph["nodes"]]
    # CRAFT sorts by step with Python's stable sort, so emission order breaks ties (first/last).
    return tuple(sorted(nodes, key=lambda e: e.step))


def _only(objects: Mapping[int, SceneObject], shape: str) -> int:
    found = [o.uid for o in objects.values() if o.shape == shape]
    if len(found) != 1:
        raise RecordError(f"a CRAFT scene has exactly one {shape}; this one has {len(found)}")
    return found[0]
