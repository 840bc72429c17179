"""sim/claims.py and the events' claims (sim/events.py, sim/outcome.py): what is true of an event, and the JSON."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from sim import claims
from sim.outcome import Event, Outcome
from sim.phyre.rollout import simulate

DATA = Path(__file__).parent / "data"
FIXTURE = [Outcome.from_dict(d) for d in json.loads((DATA / "claim_outcomes.json").read_text())]


@pytest.mark.parametrize("motion, expected, why", [
    (None, (), "no motion known"),
    ((0.0, 0.0), (), "at rest: no direction"),
    ((2.9, 0.0), (), "below MOTION_MIN"),
    ((10.0, 0.0), ("RIGHT",), "horizontal"),
    ((-10.0, 1.0), ("LEFT",), "a slight drift does not add DOWN"),
    ((10.0, 10.0), ("RIGHT", "DOWN"), "45 degrees: both"),
    ((0.0, -30.0), ("UP",), "image y down: negative is UP"),
    ((float("nan"), 0.0), (), "not finite"),
])
def test_directions(motion, expected, why) -> None:
    assert claims.directions(motion) == expected, why


@pytest.mark.parametrize("subject, target, static, dirs, turn, expected, why", [
    ("ACTION", "BLACK BAR", True, ("RIGHT",), None, ("block",), "static: the ball is deflected, nothing else"),
    ("ACTION", "GREEN BALL", False, ("RIGHT",), "CLOCKWISE", ("collision",), "a ball is pushed, never rotated"),
    ("ACTION", "GREEN BALL", False, (), None, ("block",), "a ball left at rest: the red ball is stopped by it"),
    ("ACTION", "GRAY BAR", False, ("UP",), "CLOCKWISE", ("collision", "rotation", "support"),
     "a bar lifted while it turns: pushed UP, rotated and held up"),
    ("ACTION", "GRAY BAR", False, ("RIGHT",), None, ("collision",), "a bar pushed sideways without turning"),
    ("ACTION", "GREEN BAR", False, ("DOWN",), None, ("collision",), "a bar pushed DOWN without turning"),
    ("ACTION", "GRAY BAR", False, (), "CLOCKWISE", ("rotation",), "a bar turned in place"),
    ("ACTION", "GRAY BAR", False, (), None, ("block",), "a bar that does not move: the ball is stopped"),
    ("ACTION", "BLUE JAR", None, ("LEFT",), None, ("collision",), "unknown static: taken as dynamic"),
    ("CHAIN", "GREEN BALL", False, ("LEFT",), None, ("collision",), "the green ball moves"),
    ("CHAIN", "GREEN BALL", False, (), None, ("block",), "the green ball is stopped"),
    ("CHAIN", "GREEN BAR", False, ("DOWN",), "COUNTER-CLOCKWISE", ("collision", "rotation"),
     "a green bar falls and turns"),
    ("CHAIN", "GREEN BAR", False, (), "COUNTER-CLOCKWISE", ("rotation",), "a green bar turns in place"),
    ("CHAIN", "GREEN BAR", False, ("LEFT",), None, ("collision",), "a green bar slides without turning"),
    ("CHAIN", "GREEN BAR", False, (), None, ("block",), "a green bar stopped"),
])
def test_templates(subject, target, static, dirs, turn, expected, why) -> None:
    assert claims.templates(subject, target, static, dirs, turn) == expected, why


@pytest.mark.parametrize("subject", ["ACTION", "CHAIN"])
@pytest.mark.parametrize("target", ["GREEN BALL", "BLUE JAR", "GRAY BAR", "BLACK BAR"])
@pytest.mark.parametrize("static", [True, False, None])
@pytest.mark.parametrize("dirs", [(), ("LEFT",), ("DOWN",), ("RIGHT", "UP")])
@pytest.mark.parametrize("turn", [None, "CLOCKWISE"])
def test_every_event_has_a_true_template(subject, target, static, dirs, turn) -> None:
    assert claims.templates(subject, target, static, dirs, turn)


def test_old_format_events_derive_their_claims() -> None:
    # Only the five original fields: PHYRE's colour rule makes BLACK static, directions come from `direction`.
    old = Event("ACTION", "BLACK BAR", (10.0, 20.0), "RIGHT", None)
    assert old.truth("phyre") == (("block",), ("RIGHT",))
    ball = Event("ACTION", "GREEN BALL", (10.0, 20.0), "LEFT", "CLOCKWISE")
    assert ball.truth("phyre") == (("collision",), ("LEFT",))
    assert Event("CHAIN", "GREEN BALL", (1.0, 2.0), None, None).truth("phyre") == (("block",), ())
    given = replace(ball, templates=("block",), directions=())  # a caller's own list wins
    assert given.truth("phyre") == (("block",), ())


@pytest.mark.parametrize("k", range(len(FIXTURE)))
def test_json_round_trip_keeps_the_claims(k: int) -> None:
    outcome = FIXTURE[k]
    data = outcome.to_dict()
    again = Outcome.from_dict(json.loads(json.dumps(data)))
    assert again == outcome and again.to_dict() == data
    for event in data["events"]:
        assert set(event) >= {"subject", "target", "point", "direction", "rotation", "static", "motion",
                              "templates", "directions", "verbs"}
        assert set(event["verbs"]) <= {v for vs in claims.TEMPLATE_VERBS.values() for v in vs} | {
            v for vs in claims.CHAIN_VERBS.values() for v in vs}


def test_a_static_first_contact_from_the_simulator() -> None:
    # 00001:050 is solved by a ball deflected by a static body first (scripts/outcome_claims.py found it).
    outcome = simulate("00001:050", [0.5793, 0.6970, 0.8387])
    action = next(e for e in outcome.events if e.subject == "ACTION")
    assert action.static and action.motion is None and action.direction is None and action.rotation is None
    assert action.templates == ("block",)
    assert simulate("00001:050", [0.5793, 0.6970, 0.8387]) == outcome  # deterministic


def test_the_objects_are_what_the_picture_shows() -> None:
    # Every 4th PHYRE task, and every task of the templates with bodies outside the image or jars:
    # the outcome's objects are the bodies shown, jars at their outline (tests/independent_truth.py).
    from independent_truth import shown_objects

    from sim.events import scene_objects
    from sim.phyre.tasks import all_task_ids, load_scene

    ids = [t for k, t in enumerate(all_task_ids()) if k % 4 == 0 or t[:5] in ("00004", "00005", "00009", "00020")]
    jars = hidden = 0
    for task in ids:
        scene = load_scene(task)
        objects = scene_objects(scene)
        expected = shown_objects(scene)
        assert [o.name for o in objects] == [e[0] for e in expected], task
        for o, (_, x, y, size) in zip(objects, expected, strict=True):
            assert (o.x, o.y, o.size) == (pytest.approx(x, abs=1e-3), pytest.approx(y, abs=1e-3),
                                          pytest.approx(size, abs=1e-3)), task
        jars += sum(o.name.endswith("JAR") for o in objects)
        hidden += len(scene.objects()) - len(objects)
    assert jars > 100 and hidden > 50  # the set holds both cases


def test_a_jar_is_at_its_drawn_outline() -> None:
    # 00003:000's jar: base origin (158.3158, 1.9122) world; its pieces span y -1.9122 .. 23.6878 and
    # x -10.6667 .. 10.6667 (local, unrotated), so the outline's middle is 10.8878 above the origin:
    # image y = 256 - 12.8 = 243.2; the longer side is 25.6 (the 21.3333 wide top is shorter).
    from sim.events import scene_objects
    from sim.phyre.tasks import load_scene

    jar = next(o for o in scene_objects(load_scene("00003:000")) if o.name.endswith("JAR"))
    assert (jar.x, jar.y, jar.size) == (pytest.approx(158.3158, abs=1e-4), pytest.approx(243.2, abs=1e-4),
                                        pytest.approx(25.6, abs=1e-4))
