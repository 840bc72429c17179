"""CRAFT's physics in our code: replays against CRAFT's own outputs, event rules, scenes, pictures.

The expected events and states are CRAFT's stored simulation outputs (made by its own simulator),
read from the reference folder (VAORA_CRAFT_REFERENCE); the whole dev set is in
benchmarks/fidelity_craft.py, a sample of scene types here.
"""

from __future__ import annotations

import copy
import io
import json
from collections import Counter

import numpy as np
import pytest
from PIL import Image

from sim.craft.compare import compare_records, event_keys
from sim.craft.generate import generate_scene, scene_line
from sim.craft.reference import read_jsonl, reference_file
from sim.craft.scene import scene_from_state
from sim.craft.simulate import CraftSceneError, simulate_output, simulate_record, simulate_scene_line
from sim.errors import SimError

SAMPLE = (0, 9, 18, 30, 45, 57)  # dev videos of scene types 1, 4, 7, 11, 16, 20


@pytest.fixture(scope="module")
def dev() -> list[tuple[dict, dict]]:
    scenes = list(read_jsonl(reference_file("scenes.jsonl")))
    sims = list(read_jsonl(reference_file("simulations.jsonl")))
    return list(zip(scenes, sims, strict=True))


def _spec(dev: list[tuple[dict, dict]], video: int) -> dict:
    return next(s for s, _ in dev if s["video_index"] == video)["scene_spec"]


def _coarse(output: dict, ground: int) -> tuple[frozenset, frozenset]:
    """Who enters the basket, and who hits the ground (a Collision with it)."""
    nodes = output["causal_graph"]["nodes"]
    basket = frozenset(n["objects"][1] for n in nodes if n["type"] == "ContainerEndUp")
    hits = frozenset(o for n in nodes if n["type"] == "Collision" and ground in n["objects"]
                     for o in n["objects"] if o != ground)
    return basket, hits


@pytest.mark.parametrize("video", SAMPLE)
def test_replay_reaches_crafts_outcomes(dev, video):
    # On PyPI's Box2D (2.3.0, not the later code CRAFT ran) a replay follows CRAFT's run for a while
    # and then drifts as chaos does (docs/craft.md "Fidelity"); who enters the basket and who hits
    # the ground survive that in 192 and 187 of the 198 dev outputs, and in all of this sample.
    scene, stored = next(pair for pair in dev if pair[0]["video_index"] == video)
    ours = simulate_output(scene["scene_spec"], scene["replay_controller"]["stepCount"])
    ground = next(o["uniqueID"] for o in scene["scene_spec"]["objects"] if o["shape"] == "ground")
    assert _coarse(ours, ground) == _coarse(stored["original"], ground)
    assert ours["scene_states"][0] == stored["original"]["scene_states"][0]  # the spec read back as CRAFT does
    assert event_keys(ours)[0] == event_keys(stored["original"])[0] == ("Start", -1, ())
    steps = [n["step"] for n in ours["causal_graph"]["nodes"]]
    assert steps == sorted(steps) and steps[-1] == 600


def test_variations_and_causes_follow_crafts_rules(dev):
    scene, stored = next(pair for pair in dev if pair[0]["video_index"] == SAMPLE[1])
    record = simulate_scene_line(scene)
    assert list(record["variations"]) == list(stored["variations"])  # one per dynamic object, scene order
    start = record["original"]["scene_states"][0]["scene"]["objects"]
    platforms = {o["uniqueID"] for o in start if o["shape"] == "platform"}
    for key, variation in record["variations"].items():
        left = [o["uniqueID"] for o in variation["scene_states"][0]["scene"]["objects"]]
        assert left == [o["uniqueID"] for o in start if o["uniqueID"] != int(key)]
    for which, source in (("enables", lambda k: record["original"]), ("prevents", lambda k: record["variations"][k])):
        for entry in record[which]:
            (key, event_id), = entry.items()
            node = next(n for n in source(key)["causal_graph"]["nodes"] if n["id"] == event_id)
            assert int(key) not in node["objects"] and not platforms & set(node["objects"])
    # CRAFT's own record compared with itself through the same code agrees (the comparison is sound).
    assert compare_records(stored, stored).same_enables


def test_same_spec_twice_gives_identical_records(dev):
    spec = _spec(dev, SAMPLE[2])
    assert json.dumps(simulate_record(spec)) == json.dumps(simulate_record(copy.deepcopy(spec)))


def test_geometry_gives_crafts_stored_mass_data(dev):
    from craft_native import mass_data

    codes = {"cube": 0, "triangle": 1, "circle": 2}
    seen = set()
    for scene, _ in dev:
        for obj in scene["scene_spec"]["objects"]:
            if obj["bodyType"] == 2:
                stored = (obj["massData-mass"], obj["massData-centerX"], obj["massData-centerY"], obj["massData-I"])
                assert mass_data(codes[obj["shape"]], 0 if obj["size"] == "small" else 1) == stored, obj["shape"]
                seen.add((obj["shape"], obj["size"]))
    assert len(seen) == 6  # every dynamic shape and size, 128-gon circles and truncated triangles included


def _cube_over_basket() -> dict:
    """Walls, ground, a basket at (0, -1.2) and a small cube at rest at (0, 10), angle 0."""
    spec = generate_scene(1, np.random.default_rng(0))
    keep = [o for o in spec["objects"] if o["shape"] in ("wall_l", "wall_r", "ground", "basket")]
    cube = next(o for o in spec["objects"] if o["bodyType"] == 2)
    cube = {**cube, "shape": "cube", "size": "small", "2dCoords": [0.0, 10.0], "2dLinearVelocity": [0.0, 0.0],
            "angle": 0.0, "massData-mass": 200.0, "massData-centerX": 0.0, "massData-centerY": 0.0,
            "massData-I": 133.33334350585938, "uniqueID": 9}
    basket = next(o for o in keep if o["shape"] == "basket")
    basket["2dCoords"] = [0.0, float(np.float32(-1.2))]
    return {"objects": [*keep, cube]}


def test_a_falling_cube_enters_the_basket_on_the_step_free_fall_predicts():
    # Box2D's semi-implicit Euler drops a body h^2 g n(n+1)/2 in n steps (h = 1/60, g = 15). The
    # cube's bottom (y = 9) meets the sensor's top edge (y = -1.2 + 2.5) once the drop exceeds
    # 7.7 less the two polygon skins (2 x 0.01): n(n+1) > 3686.4, so n = 61, and the contact
    # begins in the step that starts from that position: the 61st step, numbered 61.
    spec = _cube_over_basket()
    basket = next(o["uniqueID"] for o in spec["objects"] if o["shape"] == "basket")
    nodes = simulate_output(spec)["causal_graph"]["nodes"]
    entries = [n for n in nodes if n["type"] == "ContainerEndUp"]
    assert entries[0]["objects"] == [basket, 9]
    assert entries[0]["step"] == 61
    assert nodes[0]["type"] == "Start" and nodes[0]["step"] == -1 and nodes[-1] == {**nodes[-1], "type": "End", "step": 600}


def test_contacts_longer_than_20_steps_are_touching_not_collisions():
    # The cube comes to rest in the basket: its last contact lasts to the end, so it is reported as
    # StartTouching (never ended: no EndTouching after it), not as a Collision.
    nodes = simulate_output(_cube_over_basket())["causal_graph"]["nodes"]
    touching = [n for n in nodes if n["type"] == "StartTouching"]
    assert touching, "the resting contact must become StartTouching"
    last = touching[-1]
    later = [n for n in nodes if n["type"] in ("Collision", "EndTouching") and n["objects"] == last["objects"]
             and n["step"] >= last["step"]]
    assert later == []
    assert all(n["step"] <= 600 - 21 for n in touching)  # reported 21 steps after it began, before the end


def test_removing_the_only_dynamic_object_leaves_only_start_and_end():
    record = simulate_record(_cube_over_basket())
    assert list(record["variations"]) == ["9"]
    assert [n["type"] for n in record["variations"]["9"]["causal_graph"]["nodes"]] == ["Start", "End"]
    assert record["enables"] == []  # every original event involves the removed cube


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda o: o.pop("2dCoords"), "scene_spec.objects[0].2dCoords"),
        (lambda o: o.update(shape="hexagon"), "scene_spec.objects[0].shape"),
        (lambda o: o.update(angle=float("nan")), "scene_spec.objects[0].angle"),
        (lambda o: o.update(awake="yes"), "scene_spec.objects[0].awake"),
    ],
)
def test_bad_objects_are_typed_errors_naming_the_field(change, field):
    spec = _cube_over_basket()
    change(spec["objects"][0])
    with pytest.raises(CraftSceneError) as err:
        simulate_output(spec)
    assert err.value.field == field
    assert isinstance(err.value, SimError)


def test_work_is_bounded():
    spec = _cube_over_basket()
    with pytest.raises(CraftSceneError, match="step_count"):
        simulate_output(spec, step_count=10**7)
    with pytest.raises(CraftSceneError, match="objects"):
        simulate_output({"objects": spec["objects"] * 20})
    with pytest.raises(CraftSceneError, match="objects"):
        simulate_output({"objects": []})


def _signature(spec: dict) -> tuple:
    kinds = Counter(o["shape"] if o["bodyType"] == 0 else "dynamic" for o in spec["objects"])
    moving = sum(o["bodyType"] == 2 and max(map(abs, o["2dLinearVelocity"])) > 0.001 for o in spec["objects"])
    return tuple(sorted(kinds.items())), moving, [o["uniqueID"] for o in spec["objects"]]


def test_generated_scenes_have_each_types_objects_as_crafts_do(dev):
    # The dev set's scenes were made by CRAFT's own generator: per scene type, the same static
    # objects, as many dynamic ones, as many moving at the start, ids N-1..0 in creation order.
    reference = {}
    for scene, _ in dev:
        reference.setdefault(scene["simulation_id"], set()).add(repr(_signature(scene["scene_spec"])))
    for sid in range(1, 21):
        for seed in range(3):
            spec = generate_scene(sid, np.random.default_rng(seed))
            assert repr(_signature(spec)) in reference[sid], sid
            dynamic = [(o["shape"], o["color"], o["size"]) for o in spec["objects"] if o["bodyType"] == 2]
            assert len(set(dynamic)) == len(dynamic)  # never the same (shape, colour, size) twice


def test_generated_scenes_are_seeded():
    assert scene_line(5, 3, seed=1) == scene_line(5, 3, seed=1)
    assert scene_line(5, 3, seed=1)["scene_spec"] != scene_line(5, 3, seed=2)["scene_spec"]
    with pytest.raises(CraftSceneError):
        generate_scene(21, np.random.default_rng(0))


def test_scene_is_crafts_camera_square(dev):
    # CRAFT's camera shows x in [-25, 25], y in [-5, 45] on the square frame: 5.12 px a unit.
    from sim.events import scene_objects

    scene = scene_from_state(_spec(dev, 0), task_id="0")
    objects = {o.name: o for o in scene_objects(scene)}
    ground = objects["BLACK GROUND"]
    assert ground.bbox[0] == pytest.approx(0.0) and ground.bbox[2] == pytest.approx(256.0)
    assert ground.bbox[1] == pytest.approx(256 - 0.2 * 5.12) and ground.bbox[3] == pytest.approx(256 + 0.2 * 5.12)
    assert not any(o.name.endswith("WALL") for o in objects.values())
    assert sum(b.dynamic for b in scene.bodies) == 5
    names = {b.name for b in scene.bodies if b.dynamic}
    assert all(n.split()[-1] in ("CUBE", "CIRCLE", "TRIANGLE") for n in names)


def test_environment_serves_png_and_outcome(tmp_path, dev):
    from sim.craft.environment import CraftEnvironment, UnknownCraftTaskError
    from sim.craft.reference import reference_dir

    env = CraftEnvironment(reference_dir())
    task = env.task_ids()[0]
    image = Image.open(io.BytesIO(env.render_png(task)))
    assert image.size == (256, 256)
    outcome = env.simulate(task)
    assert outcome.env == "craft" and outcome.action is None and outcome.steps == 600
    assert {o.name for o in outcome.objects} >= {"BLACK GROUND", "BLACK BASKET"}
    with pytest.raises(SimError):
        env.simulate(task, action=[0.5, 0.5])
    with pytest.raises(UnknownCraftTaskError):
        env.scene("no-such-task")


def test_a_bad_scene_line_names_its_field():
    with pytest.raises(CraftSceneError) as err:
        simulate_scene_line({"video_index": "seven", "scene_spec": _cube_over_basket()})
    assert err.value.field == "video_index"
    with pytest.raises(CraftSceneError) as err:
        simulate_scene_line({"scene_spec": None})
    assert err.value.field == "scene_spec.objects"
