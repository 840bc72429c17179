"""CRAFT simulation outputs from scene specs: the original run, every object-removal variation, and
the enables/prevents lists, shaped as CRAFT writes them (one line of the dev set's simulations.jsonl).

A record (`simulate_record`) is::

    {"video_index": int, "simulation_id": int,
     "original": OUTPUT,
     "variations": {"<removed uniqueID>": OUTPUT, ...},   # one per dynamic object, in scene order
     "enables":  [{"<removed uniqueID>": <event id of the original>}, ...],
     "prevents": [{"<removed uniqueID>": <event id of that variation>}, ...]}

    OUTPUT = {"causal_graph": {"nodes": [NODE, ...], "edges": [{"from": id, "to": [id, ...]}, ...]},
              "scene_states": [{"step": 0, "scene": SCENE}, {"step": step_count, "scene": SCENE}],
              "video_filename": ""}
    NODE = {"id": int, "objects": [uniqueID, ...], "step": int,
            "type": "Start" | "End" | "Collision" | "StartTouching" | "EndTouching" | "ContainerEndUp"}
    SCENE = {"directions": {...}, "objects": [OBJECT, ...]}   # OBJECT: the scene spec's fields

Nodes come in CRAFT's order (its priority queue by step; ties as the C++ standard library's heap
leaves them), which decides "first" and "last". Event ids are ours (1, 2, ... in emission order,
unique within one output); CRAFT's are heap addresses, so never compare them across runs.
Floats are float32 values widened to float, as CRAFT's JSON holds them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sim.errors import SimError

SHAPE_CODES = {
    "cube": 0, "triangle": 1, "circle": 2, "ramp": 3, "platform": 4, "basket": 5, "table": 6,
    "wall_l": 7, "wall_r": 8, "ground": 9, "static_ball": 10,
}
SIZE_CODES = {"small": 0, "large": 1}
EVENT_TYPES = ("Start", "End", "Collision", "StartTouching", "EndTouching", "ContainerEndUp")
STEP_COUNT = 600  # every CRAFT controller: 10 s at 60 Hz
MAX_OBJECTS = 64  # CRAFT's scenes have at most 20; bounds the work of one request
MAX_STEPS = 6000
DIRECTIONS = {"above": [0.0, 1.0], "below": [0.0, -1.0], "left": [-1.0, 0.0], "right": [1.0, 0.0]}
_BOOL_FIELDS = ("active", "awake", "allowSleep", "bullet", "fixedRotation")
_FLOAT_FIELDS = (
    "angle", "angularVelocity", "linearDamping", "angularDamping", "gravityScale", "friction",
    "restitution", "density", "massData-mass", "massData-centerX", "massData-centerY", "massData-I",
)
# Upstream's variation runner leaves events with these shapes out of enables/prevents.
_IGNORED_IN_CAUSES = ("platform",)


class CraftSceneError(SimError):
    """A scene spec CRAFT's simulator cannot replay (missing field, unknown shape, bad number)."""


def _f32(value: float) -> float:
    return float(np.float32(value))


def _number(obj: Mapping[str, Any], key: str, where: str) -> float:
    value = obj.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CraftSceneError(f"{where}.{key} must be a finite number", field=f"{where}.{key}")
    if abs(value) > 1e6:
        raise CraftSceneError(f"{where}.{key} is out of range (|x| <= 1e6)", field=f"{where}.{key}")
    return float(value)


def _pair(obj: Mapping[str, Any], key: str, where: str) -> tuple[float, float]:
    value = obj.get(key)
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise CraftSceneError(f"{where}.{key} must be [x, y]", field=f"{where}.{key}")
    return _number({"x": value[0]}, "x", f"{where}.{key}"), _number({"y": value[1]}, "y", f"{where}.{key}")


def _row(obj: Any, where: str) -> list[float]:
    """One object as the native core's input columns (see native/src/craft_core.cpp, Column)."""
    if not isinstance(obj, Mapping):
        raise CraftSceneError(f"{where} must be an object", field=where)
    shape, size = obj.get("shape"), obj.get("size")
    if shape not in SHAPE_CODES:
        raise CraftSceneError(f"{where}.shape must be one of {', '.join(SHAPE_CODES)}", field=f"{where}.shape")
    if size not in SIZE_CODES:
        raise CraftSceneError(f"{where}.size must be small or large", field=f"{where}.size")
    body_type = obj.get("bodyType")
    if body_type not in (0, 1, 2) or isinstance(body_type, bool):
        raise CraftSceneError(f"{where}.bodyType must be 0, 1 or 2", field=f"{where}.bodyType")
    unique_id = obj.get("uniqueID")
    if not isinstance(unique_id, int) or isinstance(unique_id, bool) or not 0 <= unique_id < 1_000_000:
        raise CraftSceneError(f"{where}.uniqueID must be an integer in [0, 1e6)", field=f"{where}.uniqueID")
    flags = []
    for key in _BOOL_FIELDS:
        if not isinstance(obj.get(key), bool):
            raise CraftSceneError(f"{where}.{key} must be true or false", field=f"{where}.{key}")
        flags.append(float(obj[key]))
    x, y = _pair(obj, "2dCoords", where)
    vx, vy = _pair(obj, "2dLinearVelocity", where)
    floats = {key: _number(obj, key, where) for key in _FLOAT_FIELDS}
    return [
        SHAPE_CODES[shape], SIZE_CODES[size], body_type, *flags, unique_id,
        x, y, floats["angle"], vx, vy, floats["angularVelocity"], floats["linearDamping"],
        floats["angularDamping"], floats["gravityScale"], floats["friction"], floats["restitution"],
        floats["density"], floats["massData-mass"], floats["massData-centerX"], floats["massData-centerY"],
        floats["massData-I"],
    ]


def _objects(scene_spec: Any) -> list[Mapping[str, Any]]:
    if not isinstance(scene_spec, Mapping) or not isinstance(scene_spec.get("objects"), list):
        raise CraftSceneError("scene_spec must be an object with an 'objects' list", field="scene_spec.objects")
    objects = scene_spec["objects"]
    if not 1 <= len(objects) <= MAX_OBJECTS:
        raise CraftSceneError(f"scene_spec.objects must hold 1 to {MAX_OBJECTS} objects", field="scene_spec.objects")
    ids = [o.get("uniqueID") if isinstance(o, Mapping) else None for o in objects]
    if len(set(map(repr, ids))) != len(ids):
        raise CraftSceneError("scene_spec.objects: uniqueID values must be distinct", field="scene_spec.objects")
    return objects


def _scene_json(objects: Sequence[Mapping[str, Any]], state: Sequence[float]) -> dict[str, Any]:
    out = []
    for i, obj in enumerate(objects):
        x, y, angle, vx, vy, w, mass, cx, cy, inertia, awake, active = state[12 * i: 12 * i + 12]
        out.append({
            "2dCoords": [x, y], "2dLinearVelocity": [vx, vy], "active": bool(active),
            "allowSleep": obj["allowSleep"], "angle": angle, "angularDamping": _f32(obj["angularDamping"]),
            "angularVelocity": w, "awake": bool(awake), "bodyType": obj["bodyType"], "bullet": obj["bullet"],
            "color": obj.get("color", "black"), "density": _f32(obj["density"]),
            "fixedRotation": obj["fixedRotation"], "friction": _f32(obj["friction"]),
            "gravityScale": _f32(obj["gravityScale"]), "linearDamping": _f32(obj["linearDamping"]),
            "massData-I": inertia, "massData-centerX": cx, "massData-centerY": cy, "massData-mass": mass,
            "restitution": _f32(obj["restitution"]), "shape": obj["shape"], "size": obj["size"],
            "uniqueID": obj["uniqueID"],
        })
    return {"directions": dict(DIRECTIONS), "objects": out}


def _edges(nodes: list[dict[str, Any]], emitted: list[int], static: set[int]) -> list[dict[str, Any]]:
    """CRAFT's causal edges (CausalGraph.cpp): each event hangs off the latest earlier event of each
    dynamic participant (Start when none); End off every object's last event. No question reads them."""
    by_emission = sorted(range(len(nodes)), key=lambda i: emitted[i])
    per_object: dict[int, list[int]] = {}
    for i in by_emission:
        for obj in nodes[i]["objects"]:
            per_object.setdefault(obj, []).append(i)
    children: dict[int, set[int]] = {i: set() for i in range(len(nodes))}
    root = next(i for i, n in enumerate(nodes) if n["type"] == "Start")
    for i, node in enumerate(nodes):
        if node["type"] == "Start":
            continue
        if node["type"] == "End":
            for events in per_object.values():
                children[events[-1]].add(i)
            continue
        linked = False
        for obj in node["objects"]:
            if obj in static:
                continue
            events = per_object[obj]
            if nodes[events[0]]["step"] < node["step"]:
                k = 0
                while nodes[events[k + 1]]["step"] < node["step"]:
                    k += 1
                children[events[k]].add(i)
                linked = True
        if not linked:
            children[root].add(i)
    edges, seen = [], set()
    stack = [root]
    while stack:  # depth first from Start, as upstream writes them
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        targets = sorted(children[i], key=lambda j: nodes[j]["id"])
        edges.append({"from": nodes[i]["id"], "to": [nodes[j]["id"] for j in targets]})
        stack.extend(reversed([j for j in targets if j not in seen]))
    return edges


def _run(scene_spec: Mapping[str, Any], step_count: int, frame_every: int) -> tuple[dict[str, Any], list]:
    from craft_native import simulate as native_simulate

    if isinstance(step_count, bool) or not isinstance(step_count, int) or not 1 <= step_count <= MAX_STEPS:
        raise CraftSceneError(f"step_count must be an integer in [1, {MAX_STEPS}]", field="step_count")
    objects = _objects(scene_spec)
    rows = [_row(obj, f"scene_spec.objects[{i}]") for i, obj in enumerate(objects)]
    events, start, end, flat = native_simulate([v for row in rows for v in row], step_count, frame_every)
    nodes = [
        {"id": emitted + 1, "objects": [o for o in (a, b) if o >= 0], "step": step, "type": EVENT_TYPES[kind]}
        for emitted, kind, step, a, b in events
    ]
    static = {obj["uniqueID"] for obj in objects if obj["bodyType"] == 0}
    edges = _edges(nodes, [e[0] for e in events], static)
    output = {
        "causal_graph": {"nodes": nodes, "edges": edges},
        "scene_states": [{"step": 0, "scene": _scene_json(objects, start)},
                         {"step": step_count, "scene": _scene_json(objects, end)}],
        "video_filename": "",
    }
    width = 1 + 3 * len(objects)
    frames = [
        (int(flat[k]), tuple(tuple(flat[k + 1 + 3 * i: k + 4 + 3 * i]) for i in range(len(objects))))
        for k in range(0, len(flat), width)
    ]
    return output, frames


def simulate_output(scene_spec: Mapping[str, Any], step_count: int = STEP_COUNT) -> dict[str, Any]:
    """One CRAFT simulation output (causal graph and scene states) replayed from a step-0 scene spec."""
    return _run(scene_spec, step_count, 0)[0]


def simulate_frames(scene_spec: Mapping[str, Any], frame_every: int,
                    step_count: int = STEP_COUNT) -> tuple[dict[str, Any], list[tuple[int, tuple]]]:
    """The output plus poses (x, y, angle of each object, in scene order) at step 0, every
    `frame_every` steps and the last step; recording reads the bodies only, so the run is the same."""
    if isinstance(frame_every, bool) or not isinstance(frame_every, int) or not 1 <= frame_every <= MAX_STEPS:
        raise CraftSceneError(f"frame_every must be an integer in [1, {MAX_STEPS}]", field="frame_every")
    return _run(scene_spec, step_count, frame_every)


def _differing_events(source: dict[str, Any], other: dict[str, Any], removed: int, ignored: set[int]) -> list[int]:
    """Ids of `source`'s events that `other` lacks, by type and set of objects, step ignored
    (upstream framework/simulation.py, VariationRunner), leaving out the removed object's events
    and events with a platform."""
    present = {(n["type"], frozenset(n["objects"])) for n in other["causal_graph"]["nodes"]}
    out = []
    for node in source["causal_graph"]["nodes"]:
        objs = node["objects"]
        if removed in objs or any(o in ignored for o in objs):
            continue
        if (node["type"], frozenset(objs)) not in present:
            out.append(node["id"])
    return out


def simulate_record(scene_spec: Mapping[str, Any], *, video_index: int = 0, simulation_id: int = 0,
                    step_count: int = STEP_COUNT, variations: bool = True) -> dict[str, Any]:
    """The original run plus, when `variations`, one re-run without each dynamic object and the
    enables/prevents lists: everything CRAFT's question engine reads about one video."""
    original = simulate_output(scene_spec, step_count)
    record: dict[str, Any] = {"video_index": video_index, "simulation_id": simulation_id, "original": original,
                              "variations": {}, "enables": [], "prevents": []}
    if not variations:
        return record
    # Upstream removes each dynamic object from the original output's step-0 scene and replays it.
    start_objects = original["scene_states"][0]["scene"]["objects"]
    ignored = {o["uniqueID"] for o in start_objects if o["shape"] in _IGNORED_IN_CAUSES}
    for i, obj in enumerate(start_objects):
        if obj["bodyType"] == 0:
            continue
        rest = start_objects[:i] + start_objects[i + 1:]
        record["variations"][str(obj["uniqueID"])] = simulate_output({"objects": rest}, step_count)
    for key, variation in record["variations"].items():
        removed = int(key)
        record["enables"] += [{key: e} for e in _differing_events(original, variation, removed, ignored)]
        record["prevents"] += [{key: e} for e in _differing_events(variation, original, removed, ignored)]
    return record


def simulate_scene_line(line: Mapping[str, Any], variations: bool = True) -> dict[str, Any]:
    """A record from one line of CRAFT's scenes.jsonl (controller, replay_controller, scene_spec)."""
    if not isinstance(line, Mapping):
        raise CraftSceneError("a scenes.jsonl line must be an object", field="scene")
    controller = line.get("replay_controller") or line.get("controller") or {}
    step_count = controller.get("stepCount", STEP_COUNT) if isinstance(controller, Mapping) else STEP_COUNT
    ids = {}
    for key in ("video_index", "simulation_id"):
        value = line.get(key, 0)
        if isinstance(value, bool) or not isinstance(value, int):
            raise CraftSceneError(f"{key} must be an integer", field=key)
        ids[key] = value
    return simulate_record(line.get("scene_spec"), **ids, step_count=step_count, variations=variations)
