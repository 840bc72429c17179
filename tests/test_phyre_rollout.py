"""PHYRE rollouts: known solutions, agreement with the real PHYRE, outcome extraction, determinism."""

from __future__ import annotations

import json

import pytest

import sim
import sim.phyre.native as native
import sim.phyre.rollout as rollout
import sim.phyre.world as world
from sim.labels import LABEL_CELLS, WHOLE_SCENE
from sim.outcome import Outcome, SimulationStatus
from sim.phyre.rollout import run
from reference import phyre_reference

REFERENCE = phyre_reference()
ENV = sim.get("phyre")


@pytest.mark.parametrize("row", REFERENCE["solutions"], ids=lambda r: r["task_id"])
def test_a_known_solution_of_every_template_solves(row: dict) -> None:
    rollout = run(row["task_id"], row["action"], "normalized")
    assert rollout.trace is not None and rollout.trace.solved
    assert rollout.trace.first_contact[0] == row["first_contact_body"]


def test_statuses_and_first_contacts_agree_with_real_phyre() -> None:
    rows = [r for r in REFERENCE["sample"] if r["status"] != "INVALID"]
    agree = contact = 0
    for row in rows:
        outcome = ENV.simulate(row["task_id"], row["action"], "normalized")
        agree += outcome.action_status == row["status"]
        contact += outcome.first_contact_index == row["first_contact_body"]
    # The native core runs PHYRE's own Box2D: every status and first contact agrees.
    assert agree == len(rows)
    assert contact == len(rows)


def test_same_input_same_outcome() -> None:
    row = REFERENCE["solutions"][3]
    first = ENV.simulate(row["task_id"], row["action"], "normalized")
    second = ENV.simulate(row["task_id"], row["action"], "normalized")
    assert first == second and first.to_dict() == second.to_dict()


# Each engine's early exits, and how to switch them off.
LEVERS = {
    "native": (native, {"SLEEP_CHECK_EVERY": 10**9, "STOP_WHEN_DECIDED": False}),
    "pybox2d": (world, {"SLEEP_CHECK_EVERY": 10**9}),
}


@pytest.mark.parametrize("engine", sorted(LEVERS))
def test_stopping_early_changes_no_trace(engine: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(rollout, "ENGINE", rollout.make_engine(engine))
    rows = REFERENCE["solutions"][:6] + [r for r in REFERENCE["sample"] if r["status"] == "NOT_SOLVED"][:12]
    fast = [run(r["task_id"], r["action"], "normalized").trace for r in rows]
    module, off = LEVERS[engine]
    for name, value in off.items():
        monkeypatch.setattr(module, name, value)  # never stop early
    slow = [run(r["task_id"], r["action"], "normalized").trace for r in rows]
    for a, b in zip(fast, slow, strict=True):
        assert (a.steps, a.solved, a.first_contact) == (b.steps, b.solved, b.first_contact)
        assert a.first_contact_step == b.first_contact_step
        assert a.first_collision == b.first_collision and a.chain == b.chain
    assert fast == slow


def test_outcome_fields_in_image_pixels() -> None:
    row = REFERENCE["solutions"][0]
    outcome = ENV.simulate(row["task_id"], row["action"], "normalized")
    assert outcome.status is SimulationStatus.SOLVED and outcome.status.is_solved()
    assert 0 < outcome.steps < 1000
    names = [o.name for o in outcome.objects]
    assert "GREEN BALL" in names and not any("WALL" in n for n in names)
    for obj in outcome.objects:
        x0, y0, x1, y1 = obj.bbox
        assert x0 <= obj.x <= x1 and y0 <= obj.y <= y1 and obj.label in LABEL_CELLS
    bx, by, r = row["ball_px"]
    assert (outcome.action.x, outcome.action.y, outcome.action.r) == (bx, 256 - by, r)
    action_event = next(e for e in outcome.events if e.subject == "ACTION")
    assert action_event.direction in {"LEFT", "RIGHT", "UP", "DOWN"}
    assert action_event.rotation in {None, "CLOCKWISE", "COUNTER-CLOCKWISE"}
    assert action_event.target_index is not None and action_event.target_index >= 4  # never a wall
    chain = next(e for e in outcome.events if e.subject == "CHAIN")
    assert chain.target == "GREEN BALL"
    refs = {p.reference for p in outcome.placements}
    assert WHOLE_SCENE in refs and set(names) <= refs
    assert Outcome.from_dict(json.loads(json.dumps(outcome.to_dict()))).to_dict() == outcome.to_dict()


def test_invalid_actions_are_a_status_with_the_rule_that_fired() -> None:
    occluding = next(r for r in REFERENCE["sample"] if r["invalid_reason"] == "occludes_scene_body")
    outcome = ENV.simulate(occluding["task_id"], occluding["action"], "normalized")
    assert outcome.status is SimulationStatus.INVALID and outcome.status.is_invalid()
    assert outcome.invalid_reason == "occludes_scene_body" and outcome.steps == 0 and outcome.events == ()
    outside = ENV.simulate("00000:000", [2.0, 0.5, 0.5], "normalized")
    assert outside.invalid_reason == "out_of_range" and outside.action is None


def test_ball_ball_goal_uses_the_centre_distance_rule() -> None:
    # Template 00000: green ball must touch blue ball, the 0.1 px special case applies.
    scene = ENV.scene("00000:000")
    assert world._two_ball_radius(scene) is not None
    jar_task = next(t for t in ENV.task_ids() if ENV.scene(t).bodies[ENV.scene(t).goal.body2].name == "BLUE JAR")
    assert world._two_ball_radius(ENV.scene(jar_task)) is None


def test_pixel_and_normalized_spaces_run_the_same_ball() -> None:
    row = REFERENCE["solutions"][1]
    bx, by, r = row["ball_px"]
    a = ENV.simulate(row["task_id"], row["action"], "normalized")
    b = ENV.simulate(row["task_id"], [bx, 256 - by, r], "pixel")
    assert a == b
