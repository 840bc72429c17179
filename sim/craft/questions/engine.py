"""CRAFT's functional modules: run a question's program over a simulation record.

Our own implementation of the modules listed in CRAFT's `svqa/metadata.json`, with the semantics of
hucvl/craft 85c50b2 `question_generation/svqa/question_engine.py` (`docs/craft.md` lists each rule):
object attributes are read at the start scene, "moving" is |vx| or |vy| > 0.001 on a non-static body,
"hit the ground"/"collide with the basket" count only `Collision` events (contacts shorter than 20
steps), "enter the basket" is any `ContainerEndUp`, first/last follow the stable step order, and
`counterfact_events(X)` reads the run with X removed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from sim.craft.questions.record import Event, Record, RecordError

MOVING_EPS = 0.001  # question_engine.py is_object_moving: eps = 0.001
START_STEP, END_STEP = 0, -1  # start_scene_step / end_scene_step: index into [start, end] scene states


class Invalid:
    """A program that does not refer (a `unique` over not exactly one object, first of nothing)."""

    _instance: Invalid | None = None

    def __new__(cls) -> Invalid:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "INVALID"


INVALID = Invalid()
Handler = Callable[[Record, list[Any], Sequence[str]], Any]


def _moving(record: Record, uid: int, step: int) -> bool:
    scene = record.start if step == START_STEP else record.end
    o = scene.get(uid)
    if o is None:  # not in that scene state: it cannot be moving there
        return False
    return o.body_type != 0 and (abs(o.velocity[0]) > MOVING_EPS or abs(o.velocity[1]) > MOVING_EPS)


def _attr_filter(attr: str) -> Handler:
    def run(r: Record, a: list[Any], v: Sequence[str]) -> tuple[int, ...]:
        return tuple(u for u in a[0] if _matches(getattr(r.start[u], attr), v[0]))
    return run


def _matches(have: str, want: str) -> bool:
    # CRAFT's filter keeps an object when `value == atr or value in atr` (a substring test).
    return want == have or want in have


def _query(attr: str) -> Handler:
    return lambda r, a, v: getattr(r.start[a[0]], attr)


def _unique(r: Record, a: list[Any], v: Sequence[str]) -> Any:
    return a[0][0] if len(a[0]) == 1 else INVALID


def _touches(uid: int) -> Callable[[Event], bool]:
    return lambda e: e.type == "Collision" and uid in e.objects[:2]


def _with(pred: Callable[[Record], Callable[[Event], bool]]) -> Handler:
    return lambda r, a, v: tuple(e for e in a[0] if pred(r)(e))


def _with_list(pred: Callable[[Record], Callable[[Event], bool]]) -> Handler:
    return lambda r, a, v: tuple(tuple(e for e in es if pred(r)(e)) for es in a[0])


def _of_type(kind: str) -> Callable[[Record], Callable[[Event], bool]]:
    return lambda r: (lambda e: e.type == kind)


def _dyn_collision(r: Record) -> Callable[[Event], bool]:
    def ok(e: Event) -> bool:
        return e.type == "Collision" and all(r.start[u].body_type != 0 for u in e.objects[:2])
    return ok


def _objects_of(events: Sequence[Event]) -> tuple[int, ...]:
    # CRAFT collects objects[0] and objects[1] of each event into a set.
    return tuple(sorted({u for e in events for u in e.objects[:2]}))


def _first(r: Record, a: list[Any], v: Sequence[str]) -> Any:
    return a[0][0] if a[0] else INVALID


def _last(r: Record, a: list[Any], v: Sequence[str]) -> Any:
    return a[0][-1] if a[0] else INVALID


def _partner(r: Record, a: list[Any], v: Sequence[str]) -> Any:
    uid, event = a
    if len(event.objects) != 2:
        return INVALID
    return event.objects[0] if event.objects[0] != uid else event.objects[1]


HANDLERS: Mapping[str, Handler] = {
    "start_scene": lambda r, a, v: tuple(r.start_order),
    "end_scene": lambda r, a, v: tuple(r.end),
    "filter_color": _attr_filter("color"),
    "filter_shape": _attr_filter("shape"),
    "filter_size": _attr_filter("size"),
    "unique": _unique,
    "as_list": lambda r, a, v: (a[0],),
    "union": lambda r, a, v: tuple(sorted(set(a[0]) | set(a[1]))),
    "intersect": lambda r, a, v: tuple(sorted(set(a[0]) & set(a[1]))),
    "difference": lambda r, a, v: tuple(sorted(set(a[0]) - set(a[1]))),
    "intersect_list": lambda r, a, v: tuple(tuple(sorted(set(s) & set(a[1]))) for s in a[0]),
    "count": lambda r, a, v: len(a[0]),
    "exist": lambda r, a, v: len(a[0]) > 0,
    "event_exist": lambda r, a, v: len(a[0]) > 0,
    "exist_list": lambda r, a, v: tuple(len(s) > 0 for s in a[0]),
    "any_true": lambda r, a, v: True in a[0],
    "any_false": lambda r, a, v: False in a[0],
    "equal_color": lambda r, a, v: a[0] == a[1],
    "equal_shape": lambda r, a, v: a[0] == a[1],
    "equal_size": lambda r, a, v: a[0] == a[1],
    "equal_integer": lambda r, a, v: a[0] == a[1],
    "equal_object": lambda r, a, v: a[0] == a[1],
    "less_than": lambda r, a, v: a[0] < a[1],
    "greater_than": lambda r, a, v: a[0] > a[1],
    "query_color": _query("color"),
    "query_shape": _query("shape"),
    "query_size": _query("size"),
    "events": lambda r, a, v: r.events,
    "filter_events": lambda r, a, v: tuple(e for e in a[0] if a[1] in e.objects),
    "filter_collision": _with(_of_type("Collision")),
    "filter_collision_with_dynamics": _with(_dyn_collision),
    "filter_enter_container": _with(_of_type("ContainerEndUp")),
    "filter_enter_container_list": _with_list(_of_type("ContainerEndUp")),
    "filter_collide_ground": _with(lambda r: _touches(r.ground)),
    "filter_collide_ground_list": _with_list(lambda r: _touches(r.ground)),
    "filter_collide_basket": _with(lambda r: _touches(r.basket)),
    "filter_collide_basket_list": _with_list(lambda r: _touches(r.basket)),
    "filter_first": _first,
    "filter_last": _last,
    "event_partner": _partner,
    "filter_moving_objects": lambda r, a, v: tuple(u for u in a[0] if _moving(r, u, a[1])),
    "filter_stationary_objects": lambda r, a, v: tuple(u for u in a[0] if not _moving(r, u, a[1])),
    "filter_objects_from_events": lambda r, a, v: _objects_of(a[0]),
    "filter_objects_from_events_list": lambda r, a, v: tuple(_objects_of(es) for es in a[0]),
    "filter_dynamic_objects": lambda r, a, v: tuple(u for u in a[0] if r.start[u].body_type != 0),
    "start_scene_step": lambda r, a, v: START_STEP,
    "end_scene_step": lambda r, a, v: END_STEP,
    "counterfact_events": lambda r, a, v: r.variation(a[0]),
    "counterfact_events_list": lambda r, a, v: tuple(r.variation(u) for u in a[0]),
    "filter_before": lambda r, a, v: tuple(e for e in a[0] if e.step < a[1].step),
    "filter_after": lambda r, a, v: tuple(e for e in a[0] if e.step > a[1].step),
    "is_before": lambda r, a, v: a[0].step < a[1].step,
    "is_after": lambda r, a, v: a[0].step > a[1].step,
}


class ProgramError(ValueError):
    """A program names an unknown function or a node input that does not exist."""


def run_program(program: Sequence[Mapping[str, Any]], record: Record) -> list[Any]:
    """Every node's output, in order; stops at the first `INVALID` (which is then the last output).

    A node is `{"type", "inputs": [node indices], "value_inputs": [values]}` (CRAFT's question records;
    `side_inputs` is read too). Raises `ProgramError` for a malformed program, `RecordError` when the
    record lacks a variation the program needs.
    """
    outputs: list[Any] = []
    for i, node in enumerate(program):
        kind = node.get("type")
        handler = HANDLERS.get(kind)  # type: ignore[arg-type]
        if handler is None:
            raise ProgramError(f"program node {i}: unknown function {kind!r}")
        try:
            args = [outputs[j] for j in node.get("inputs", ())]
        except (IndexError, TypeError):
            raise ProgramError(f"program node {i}: inputs {node.get('inputs')!r} are not earlier nodes") from None
        values = node.get("value_inputs") or node.get("side_inputs") or ()
        try:
            out = handler(record, args, values)
        except RecordError:
            raise
        except (KeyError, IndexError, TypeError, AttributeError) as exc:
            raise ProgramError(f"program node {i} ({kind}): {exc!r}") from exc
        outputs.append(out)
        if out is INVALID:
            break
    return outputs


def execute(program: Sequence[Mapping[str, Any]], record: Record) -> Any:
    """The program's answer (bool, int or str), or `INVALID`."""
    outputs = run_program(program, record)
    return outputs[-1] if outputs else INVALID


def answer_str(value: Any) -> str:
    """CRAFT's `answer_str`: `True`/`False`, a count in digits, or a colour/shape/size word."""
    if value is INVALID:
        return "INVALID"
    return str(value)
