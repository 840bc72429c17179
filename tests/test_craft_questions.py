"""sim/craft/questions: CRAFT's programs on CRAFT's own records, counterfactuals, generator, filters.

Expected values come from CRAFT's own data (the dev set made by CRAFT's generator: stored answers,
filter flags, the set of templates it instantiated per video) or from the raw JSON read directly here.
"""

from __future__ import annotations

import json
from collections import Counter, defaultdict

import numpy as np
import pytest

from sim.craft.questions import (
    CATEGORIES,
    INVALID,
    Record,
    RecordError,
    agreement,
    answer_all,
    balance,
    execute,
    generate_for_record,
    perturb_spec,
    post_process,
    question_files,
    read_jsonl,
    reference_dir,
    run_program,
    sieve,
)


@pytest.fixture(scope="module")
def sims() -> list[dict]:
    return read_jsonl("simulations.jsonl")


@pytest.fixture(scope="module")
def questions() -> list[dict]:
    return read_jsonl("questions.jsonl")


@pytest.fixture(scope="module")
def records(sims: list[dict]) -> dict[int, Record]:
    return {s["video_index"]: Record.from_dict(s) for s in sims}


def test_every_dev_program_gives_its_stored_answer(sims: list[dict], questions: list[dict]) -> None:
    results = answer_all(sims, questions)
    assert len(results) == len(questions)
    table = agreement(results)
    assert set(table) == set(CATEGORIES) | {"overall"}
    for category in CATEGORIES:
        assert table[category]["rate"] == 1.0, category
    assert table["overall"]["agree"] == len(questions)


def _raw_events(graph: dict) -> list[dict]:
    return sorted(graph["nodes"], key=lambda n: n["step"])


def _hits_ground(graph: dict, ground: int, uid: int) -> bool:
    return any(n["type"] == "Collision" and ground in n["objects"] and uid in n["objects"]
               for n in graph["nodes"])


def test_counterfactual_ground_answers_follow_the_variation(sims: list[dict], questions: list[dict]) -> None:
    """counterfactual_1 ("will A hit the ground if B is removed?"), derived from B's variation's raw nodes."""
    by_video = {s["video_index"]: s for s in sims}
    checked = 0
    for q in questions:
        if q["template_id"] != "counterfactual_1":
            continue
        sim = by_video[q["video_index"]]
        objs = sim["original"]["scene_states"][0]["scene"]["objects"]
        ground = next(o["uniqueID"] for o in objs if o["shape"] == "ground")
        uniques = [i for i, n in enumerate(q["program"]) if n["type"] == "unique"]
        rec = Record.from_dict(sim)
        outs = run_program(q["program"], rec)
        removed = outs[q["program"][[n["type"] for n in q["program"]].index("counterfact_events")]["inputs"][0]]
        asked = next(outs[i] for i in uniques if outs[i] != removed)
        expected = _hits_ground(sim["variations"][str(removed)]["causal_graph"], ground, asked)
        assert q["answer"] is expected
        assert execute(q["program"], rec) is expected
        checked += 1
    assert checked >= 30


def test_touching_the_ground_is_not_hitting_it(records: dict[int, Record]) -> None:
    """A StartTouching with the ground (contact longer than 20 steps) does not count as "hit the ground"."""
    program = [
        {"type": "events", "inputs": [], "value_inputs": []},
        {"type": "filter_collide_ground", "inputs": [0], "value_inputs": []},
    ]
    seen = 0
    for rec in records.values():
        touching = {u for e in rec.events if e.type == "StartTouching" and rec.ground in e.objects
                    for u in e.objects}
        hits = execute(program, rec)
        assert all(e.type == "Collision" for e in hits)
        seen += bool(touching)
    assert seen > 0


def test_missing_variation_is_a_record_error(sims: list[dict], questions: list[dict]) -> None:
    q = next(q for q in questions if q["category"] == "counterfactual")
    sim = dict(next(s for s in sims if s["video_index"] == q["video_index"]))
    sim["variations"] = {}
    [result] = answer_all([sim], [q])
    assert result.answer is None and "variation" in (result.error or "")
    assert not result.agree
    [none] = answer_all([], [q])
    assert none.error and "no simulation record" in none.error
    with pytest.raises(RecordError):
        Record.from_dict({"original": {}})


def test_unique_over_nothing_is_invalid(records: dict[int, Record]) -> None:
    rec = next(iter(records.values()))
    program = [
        {"type": "start_scene", "inputs": [], "value_inputs": []},
        {"type": "filter_color", "inputs": [0], "value_inputs": ["no-such-colour"]},
        {"type": "unique", "inputs": [1], "value_inputs": []},
        {"type": "query_shape", "inputs": [2], "value_inputs": []},
    ]
    assert execute(program, rec) is INVALID


def test_generator_instantiates_the_templates_crafts_generator_did(
    records: dict[int, Record], questions: list[dict]
) -> None:
    """CRAFT's DFS instantiates a template exactly when some filling runs, so the sets must agree per video."""
    upstream: dict[int, set[str]] = defaultdict(set)
    for q in questions:
        upstream[q["video_index"]].add(q["template_id"])
    files = question_files()
    rng = np.random.default_rng(7)
    for vi in sorted(records)[:8]:
        made = generate_for_record(records[vi], files, rng)
        assert {q["template_id"] for q in made} == upstream[vi], vi
        for q in made:
            assert execute(q["program"], records[vi]) == q["answer"]
            assert str(q["answer"]) == q["answer_str"]
            assert "*" not in q["question"] and "<" not in q["question"]


def test_generator_is_seeded(records: dict[int, Record]) -> None:
    rec = records[sorted(records)[0]]
    files = question_files()
    a = generate_for_record(rec, files, np.random.default_rng(3))
    b = generate_for_record(rec, files, np.random.default_rng(3))
    c = generate_for_record(rec, files, np.random.default_rng(4))
    assert json.dumps(a) == json.dumps(b)
    assert json.dumps(a) != json.dumps(c)


def test_post_process_matches_crafts_flags(records: dict[int, Record], questions: list[dict]) -> None:
    survivors = [q for q in questions if q["kept_after_perturbation_sieve"]]
    kept = {(q["video_index"], q["question_index"])
            for vi, rec in records.items()
            for q in post_process([q for q in survivors if q["video_index"] == vi], rec)}
    expected = {(q["video_index"], q["question_index"]) for q in questions if q["kept_after_postprocess"]}
    assert kept == expected


def test_balance_equalises_answers_within_scene_type_and_template() -> None:
    rows = (
        [{"simulation_id": 1, "template_id": "enable_0", "answer_str": "False"}] * 9
        + [{"simulation_id": 1, "template_id": "enable_0", "answer_str": "True"}] * 3
        + [{"simulation_id": 1, "template_id": "enable_3", "answer_str": "0"}] * 5  # one answer: purged
        + [{"simulation_id": 2, "template_id": "descriptive_7", "answer_str": a} for a in "0011134"]
    )
    rows = [dict(r, i=i) for i, r in enumerate(rows)]
    out = balance(rows, np.random.default_rng(0))
    got = Counter((r["simulation_id"], r["template_id"], r["answer_str"]) for r in out)
    assert got == Counter({(1, "enable_0", "False"): 3, (1, "enable_0", "True"): 3,
                           (2, "descriptive_7", "0"): 2, (2, "descriptive_7", "1"): 2,
                           (2, "descriptive_7", "3"): 1, (2, "descriptive_7", "4"): 1})
    assert [r["i"] for r in out] == sorted(r["i"] for r in out)


def test_sieve_keeps_answers_that_hold_on_noisy_variations(
    sims: list[dict], records: dict[int, Record], questions: list[dict]
) -> None:
    vi = sorted(records)[0]
    sim = next(s for s in sims if s["video_index"] == vi)
    rec = records[vi]
    mine = [q for q in questions if q["video_index"] == vi]
    assert sieve(mine, rec, [rec, rec]) == mine  # identical runs change nothing
    # A "noisy" run whose variations all equal the original run: questions about removal change.
    flat = Record.from_dict({**sim, "variations": {str(k): sim["original"] for k in rec.variations}})
    kept = sieve(mine, rec, [flat])
    dropped = [q for q in mine if q not in kept]
    assert dropped and all(any(n["type"].startswith("counterfact") for n in q["program"]) for q in dropped)


def test_perturb_spec_moves_only_dynamic_bodies_with_velocity() -> None:
    spec = {"objects": [
        {"bodyType": 0, "2dCoords": [1.0, 2.0], "2dLinearVelocity": [0.0, 0.0], "angle": 0.5},
        {"bodyType": 2, "2dCoords": [1.0, 2.0], "2dLinearVelocity": [0.0, 0.0], "angle": 3.0},
        {"bodyType": 2, "2dCoords": [1.0, 2.0], "2dLinearVelocity": [4.0, -1.0], "angle": 3.0},
    ], "directions": {}}
    out = perturb_spec(spec, np.random.default_rng(1))
    assert out["objects"][0] == spec["objects"][0]
    assert out["objects"][1]["2dCoords"] == [1.0, 2.0] and out["objects"][1]["angle"] != 3.0
    moved = out["objects"][2]
    scale = moved["2dLinearVelocity"][0] / 4.0
    assert abs(scale - 1) <= 0.02 and moved["2dLinearVelocity"][1] == pytest.approx(-scale)
    dx = moved["2dCoords"][0] - 1.0
    assert dx == pytest.approx(moved["2dCoords"][1] - 2.0) and abs(dx) <= 0.2
    assert spec["objects"][2]["2dCoords"] == [1.0, 2.0]  # input untouched


def test_reference_dir_comes_from_the_setting(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    from sim.craft.questions import CraftReferenceMissingError

    monkeypatch.setenv("VAORA_CRAFT_REFERENCE", str(tmp_path))
    assert reference_dir() == tmp_path
    with pytest.raises(CraftReferenceMissingError, match="VAORA_CRAFT_REFERENCE"):
        read_jsonl("questions.jsonl")


def test_tasks_of_the_dev_set(questions: list[dict]) -> None:
    from sim.craft.questions import CraftTasks, UnknownQuestionError, prompt_text

    tasks = CraftTasks(reference_dir())
    ids = tasks.task_ids()
    assert len(ids) == len(questions)
    by_category = Counter(q["category"] for q in questions)
    for category in CATEGORIES:
        assert len(tasks.task_ids(category)) == by_category[category]
    q = questions[5]
    tid = f"{q['video_index']}:{q['question_index']}"
    item = tasks.question(tid)
    assert (item.question, item.answer, item.category) == (q["question"], q["answer_str"], q["category"])
    assert tasks.prompt(tid) == prompt_text(q["question"])
    assert tasks.scene_line(tid)["video_index"] == q["video_index"]
    with pytest.raises(UnknownQuestionError, match="video_index"):
        tasks.question("nope")
    with pytest.raises(ValueError, match="known"):
        tasks.task_ids("nope")
