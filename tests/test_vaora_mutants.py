"""Rules of the reward that a mutation of the code would break silently, each pinned by a hand-worked case.

Each expected value is derived here from the rule's statement (the paper's formulas, docs/reward.md), not
read from the scorer: the cases were chosen where a changed operator, constant or branch of the rule
gives a different number (`make mutation`, benchmarks/mutation.md).
"""

from __future__ import annotations


import math
from dataclasses import replace

import pytest

from service.vaora import SECTIONS, GatedReward, GroundingReward, RewardConfig, VaoraReward, parse, parse_action, score
from service.vaora.breakdown import Details, RewardBreakdown, Verdict
from service.vaora.executed import CENTRE_TOLERANCE, RADIUS_TOLERANCE, executed_outcome, same_action
from service.vaora.grounding import grounding_score
from service.vaora.truth import TrueObject, Truth, clip, index_objects, norm_name, on_screen, read_truth
from sim.outcome import Action, Event, Outcome, Placement, SceneObject, SimulationStatus

BALL = SceneObject(name="GREEN BALL", x=100.0, y=100.0, size=20.0, bbox=(90.0, 90.0, 110.0, 110.0),
                   label="CENTER")
HIT = Event(subject="ACTION", target="GREEN BALL", point=(100.0, 90.0), direction="DOWN", rotation=None)


def _scene(body: str) -> str:
    return f"<scene_answer>\n{body}\n</scene_answer>"


def _ran(action: Action | None, status: SimulationStatus | None, events: tuple = (HIT,)) -> Outcome:
    """An outcome with every field of an executed run set to something other than its default."""
    return Outcome(env="phyre", objects=(BALL,), action=action, status=status, task_id="00000:000",
                   invalid_reason="bad" if status is SimulationStatus.INVALID else None, steps=7, events=events,
                   placements=(Placement(reference="GREEN BALL", label="TOP"),), first_contact_index=0)


# ---- the executed action (service/vaora/executed.py) -------------------------------------------------

@pytest.mark.parametrize("written, executed, same", [
    ((50, 40, 10), Action(50, 40, 10), True),
    ((50, 40, 10), Action(50 + CENTRE_TOLERANCE, 40, 10), True),  # the tolerances are inclusive
    ((50, 40, 10), Action(50, 40 - CENTRE_TOLERANCE, 10), True),
    ((50, 40, 10), Action(50, 40, 10 + RADIUS_TOLERANCE), True),
    ((50, 40, 10), Action(50 + 1.01, 40, 10), False),
    ((50, 40, 10), Action(50, 40 + 1.01, 10), False),
    ((50, 40, 10), Action(50, 40, 10.51), False),
    ((50, 40, 10), Action(50, 40, 0.0, tool="obj1"), True),  # a tool has no radius: r is not compared
    ((50, 40, 5), Action(50, 40, 1.0), False),  # a radius of 1 is compared like any other
])
def test_the_executed_action_is_the_written_one_up_to_the_quantisation(written, executed, same) -> None:
    assert same_action(written, _ran(executed, SimulationStatus.NOT_SOLVED)) is same


def test_nothing_executed_is_no_action_of_the_completion() -> None:
    assert same_action((50, 40, 10), _ran(None, None, ())) is False


@pytest.mark.parametrize("action, status, events", [
    (Action(90, 40, 10), SimulationStatus.NOT_SOLVED, ()),  # another action, no events
    (None, SimulationStatus.INVALID, ()),  # a status without an action
    (Action(90, 40, 10), None, ()),  # an action without a status
    (None, None, (HIT,)),  # events without an action
    (Action(90, 40, 10), SimulationStatus.SOLVED, (HIT,)),
])
def test_a_callers_outcome_of_another_action_is_the_scene_with_nothing_executed(action, status, events) -> None:
    """Every field an executed run sets is reset: as the service scores an action it does not run."""
    reasoning = parse("<action>[50, 40, 10]</action>")
    got = executed_outcome(reasoning, _ran(action, status, events))
    assert (got.action, got.status, got.invalid_reason, got.steps, got.events, got.placements,
            got.first_contact_index) == (None, None, None, 0, (), (), None)
    assert got.objects == (BALL,) and got.task_id == "00000:000" and got.env == "phyre"


def test_an_outcome_with_nothing_executed_is_kept_as_it_is() -> None:
    reasoning = parse("<action>[50, 40, 10]</action>")
    quiet = _ran(None, None, ())
    assert executed_outcome(reasoning, quiet) is quiet  # steps and placements as the caller sent them
    own = _ran(Action(50.5, 40, 10), SimulationStatus.SOLVED)
    assert executed_outcome(reasoning, own) is own
    assert executed_outcome(parse("<action>[50, 40, 99]</action>"), own).action is None  # out of range


# ---- the format rule when the text is not the prompt's exact layout (parse._format_ok) -------------------

def _layout(gap: str = "\n") -> str:
    """The seven sections in order with upper-case tags (a spelling the fast path leaves to the tag scan)."""
    return gap.join(f"<{s.upper()}>\nx\n</{s.upper()}>" for s in SECTIONS)


@pytest.mark.parametrize("text, ok, why", [
    (_layout(), True, "the seven sections, tags in any case"),
    ("x" + _layout(), False, "one character before the first section"),
    (_layout() + "\nDone.", False, "text after the last section"),
    (_layout(" ok "), False, "words between two sections"),
    (_layout().replace("<SCENE_REASONING>", "</SCENE_REASONING>", 1), False, "a section opened by a closing tag"),
    (_layout().replace("</ACTION>", "<ACTION>"), False, "a section closed by an opening tag"),
    (_layout().replace("\nx\n</SCENE_ANSWER>", "\nuse <b>bold</b>\n</SCENE_ANSWER>"), False, "another tag"),
    (_layout().replace("\nx\n</SCENE_ANSWER>", "\nx < y\n</SCENE_ANSWER>"), True, "a `<` that is no tag"),
])
def test_format_ok_outside_the_fast_path(text: str, ok: bool, why: str) -> None:
    assert parse(text).format_ok is ok, why


def test_parse_reads_a_non_text_completion_as_empty() -> None:
    assert parse_action(None) is None and parse_action(51) is None  # type: ignore[arg-type]
    assert parse(None).action_error == "missing"  # type: ignore[arg-type]


# ---- the truth's index of a plain object list (truth.index_objects, grounding.grounding_score) -------------

def _true(name: str, x: float, visible: bool = True, group: int = 0) -> TrueObject:
    return TrueObject(name, x, 50.0, 10.0, "LEFT", (x - 5, 45.0, x + 5, 55.0), x, 50.0, group, visible)


def test_an_object_after_a_hidden_one_is_indexed() -> None:
    objects = [_true("GRAY BAR", 0.0, visible=False, group=0), _true("GREEN BALL", 40.0, group=1)]
    by_name, copies = index_objects(objects)
    assert by_name == {"GREEN BALL": (1,)} and copies == {}
    line = parse(_scene("[GREEN BALL] is at [LEFT] [40, 50] with size [10]")).scene
    r_g, verdicts = grounding_score(line, objects)
    assert verdicts[0].reason == "matched" and r_g == pytest.approx(0.2)  # w_g * (1/2 * 1 + 1/2 * 1)


def test_a_coincident_copy_is_matched_by_the_repeated_line() -> None:
    objects = [_true("GREEN BALL", 40.0, group=0), _true("GREEN BALL", 40.0, group=0)]
    assert index_objects(objects) == ({"GREEN BALL": (0,)}, {0: (1,)})
    lines = parse(_scene("[GREEN BALL] is at [LEFT] [40, 50] with size [10]\n" * 2)).scene
    r_g, verdicts = grounding_score(lines, objects)
    assert [(v.reason, v.match) for v in verdicts] == [("matched", 0), ("coincident", 1)]
    assert r_g == pytest.approx(0.2)  # the copy neither scores nor costs


# ---- the JSON form (docs/reward.md "to_dict() always has the same keys") ---------------------------------

def test_the_json_form_has_the_documented_keys_and_values() -> None:
    matched = Verdict(2, "[GREEN BALL] is at ...", "matched", 0.5, 3)
    bad = Verdict(0, "junk", "unparsed", 0.0, None)
    assert matched.to_dict() == {"index": 2, "text": "[GREEN BALL] is at ...", "reason": "matched", "score": 0.5,
                                 "match": 3}
    details = Details((matched, bad), (bad,), (), "ok", False)
    assert details.to_dict() == {
        "scene": [matched.to_dict(), bad.to_dict()], "collision": [bad.to_dict()], "placement": [],
        "action": "ok", "truncated": False, "n_bad": {"scene": 1, "collision": 1, "placement": 0},
        "omitted": {"scene": 0, "collision": 0, "placement": 0},
    }
    # A breakdown cut to the first verdicts still counts every bad line (n_bad given) and the omitted ones.
    cut = Details((bad,), (), (), "missing", True, (300, 0, 2), (299, 0, 0))
    assert cut.to_dict()["n_bad"] == {"scene": 300, "collision": 0, "placement": 2}
    assert cut.to_dict()["omitted"] == {"scene": 299, "collision": 0, "placement": 0}
    b = RewardBreakdown(gated=1.5, grounding=0.25, placement=0.5, collision=0.0, p_success=1.0, success=True,
                        format_ok=True, action=(51.0, 39.0, 23.0), score=1.75, details=details)
    assert b.to_dict()["action"] == [51.0, 39.0, 23.0]
    assert replace(b, action=None).to_dict()["action"] is None


# ---- scene lines: a matched verdict names its line (grounding._scene_verdict) ----------------------------

@pytest.mark.parametrize("preset", ["vaora", "vaora-strict"])
def test_a_matched_scene_verdict_keeps_its_lines_index_and_text(preset: str) -> None:
    outcome = Outcome(env="phyre", objects=(BALL, replace(BALL, name="BLUE BALL", x=200.0,
                                                          bbox=(190.0, 90.0, 210.0, 110.0), label="RIGHT"),
                                            replace(BALL, name="BLUE BALL", x=20.0, bbox=(10.0, 90.0, 30.0, 110.0),
                                                    label="LEFT")))
    lines = ["junk", "[GREEN BALL] is at [CENTER] [100, 100] with size [20]",
             "[BLUE BALL] is at [RIGHT] [200, 100] with size [20]"]
    b = score(_scene("\n".join(lines)), outcome, None, preset=preset)
    assert [(v.index, v.text, v.reason) for v in b.details.scene] == [
        (0, "junk", "unparsed"), (1, lines[1], "matched"), (2, lines[2], "matched")]
    assert [v.match for v in b.details.scene] == [None, 0, 1]  # the blue ball at x = 200, not at 20


# ---- causal lines: the contact point must lie in [0, 256]^2, edges included (score._point_in_range) --------

@pytest.mark.parametrize("x, y, in_range", [
    (0, 0, True), (256, 256, True), (0, 256, True), (-1, 90, False), (100, -1, False), (257, 90, False),
    (100, 257, False),
])
def test_a_causal_point_outside_the_picture_is_a_bad_line(x: float, y: float, in_range: bool) -> None:
    line = f"The [RED BALL] should [HIT] the [GREEN BALL] at [{x}, {y}] to push it towards [DOWN]."
    completion = f"<causal_actions_answer>\n{line}\n</causal_actions_answer>\n<action>[50, 40, 10]</action>"
    b = score(completion, _ran(Action(50, 40, 10), SimulationStatus.NOT_SOLVED), 1.0)
    (verdict,) = b.details.collision
    assert (verdict.reason != "out_of_range") is in_range, verdict


# ---- trainer rewards: one component each, equal only to the same component with the same config ----------

def test_trainer_rewards_of_different_components_are_different() -> None:
    assert VaoraReward() == VaoraReward() and hash(VaoraReward()) == hash(VaoraReward())
    assert VaoraReward() != GatedReward() and GatedReward() != GroundingReward()
    assert VaoraReward() != VaoraReward(RewardConfig(w_grounding=0.5))


# ---- the truth of a caller's outcome (service/vaora/truth.py) ---------------------------------------------

@pytest.mark.parametrize("name, normal", [
    ("green ball", "GREEN BALL"), ("green-ball", "GREEN BALL"), ("green_ball", "GREEN BALL"),
    ("green  ball", "GREEN BALL"), (" green ball", "GREEN BALL"), ("green ball ", "GREEN BALL"),
    ("dark-green_ball", "DARK GREEN BALL"), ("GREEN BALL", "GREEN BALL"),
])
def test_a_name_is_upper_case_words_joined_by_one_space(name: str, normal: str) -> None:
    assert norm_name(name) == normal


@pytest.mark.parametrize("bbox, shown", [
    ((-20.0, 10.0, 0.0, 20.0), True), ((10.0, -20.0, 20.0, 0.0), True),  # touching the left, the top edge
    ((256.0, 10.0, 270.0, 20.0), True), ((10.0, 256.0, 20.0, 270.0), True),  # touching the right, the bottom
    ((-20.0, 10.0, -0.5, 20.0), False), ((10.0, -20.0, 20.0, -0.5), False),
    ((256.5, 10.0, 270.0, 20.0), False), ((10.0, 256.5, 20.0, 270.0), False),
])
def test_an_object_is_shown_when_its_bbox_meets_the_closed_picture(bbox, shown: bool) -> None:
    assert on_screen(bbox) is shown


def test_the_clip_is_the_prompts_range() -> None:
    assert (clip(-5.0), clip(0.0), clip(17.5), clip(255.0), clip(300.0)) == (0.0, 0.0, 17.5, 255.0, 255.0)


def _truth(objects: tuple[TrueObject, ...], action: tuple[float, float] | None) -> Truth:
    return Truth(objects, {"GREEN BALL": tuple(range(len(objects)))}, (), action)


@pytest.mark.parametrize("a, b, action", [
    ((80.0, 200.0), (52.0, 0.0), (50.0, 200.0)),  # a is 30 px away, b 200 px (b is nearer along x alone)
    ((100.0, 100.0), (0.0, 100.0), (100.0, 100.0)),  # a is at the action
    ((100.0, 100.0), (100.0, 0.0), (100.0, 100.0)),
])
def test_a_shared_reference_is_the_object_nearest_the_action(a, b, action) -> None:
    objects = tuple(_true("GREEN BALL", 0.0) for _ in range(2))
    objects = (replace(objects[0], cx=a[0], cy=a[1]), replace(objects[1], cx=b[0], cy=b[1], group=1))
    assert _truth(objects, action).reference("GREEN BALL") == 0
    assert _truth(objects[::-1], action).reference("GREEN BALL") == 1
    assert _truth(objects, None).reference("GREEN BALL") == 0  # nothing executed: the first


def test_any_non_finite_coordinate_is_refused_wherever_it_is() -> None:
    later = replace(BALL, name="BLUE BALL", x=30.0, bbox=(20.0, 90.0, 40.0, 110.0))
    bad_object = Outcome(env="phyre", objects=(replace(BALL, bbox=(90.0, 90.0, math.nan, 110.0)), later),
                         action=Action(50, 40, 10),
                         status=SimulationStatus.NOT_SOLVED, events=(HIT,))
    bad_event = Outcome(env="phyre", objects=(BALL,), events=(replace(HIT, point=(math.inf, 90.0)),))
    for outcome in (bad_object, bad_event):
        with pytest.raises(ValueError, match="^outcome holds a non-finite coordinate; objects, events and action"):
            read_truth(outcome)


def test_a_hidden_object_is_nobodys_copy() -> None:
    """An object outside the picture states (clipped) what a shown one beside it states; it is neither
    the other's original nor its copy, and the shown one is listed under its name."""
    hidden = SceneObject(name="GREEN BALL", x=-30.0, y=100.0, size=20.0, bbox=(-40.0, 90.0, -20.0, 110.0),
                         label="LEFT")
    shown = SceneObject(name="GREEN BALL", x=-3.0, y=100.0, size=20.0, bbox=(-13.0, 90.0, 7.0, 110.0),
                        label="LEFT")
    truth = read_truth(Outcome(env="phyre", objects=(hidden, shown)))
    assert [(o.visible, o.group) for o in truth.objects] == [(False, 0), (True, 1)]
    assert truth.by_name == {"GREEN BALL": (1,)} and truth.copies == {}


def test_coincident_copies_are_indexed_by_position() -> None:
    truth = read_truth(Outcome(env="phyre", objects=(BALL, replace(BALL, name="BLUE BALL", x=20.0), BALL, BALL)))
    assert [o.group for o in truth.objects] == [0, 1, 0, 0]
    assert truth.by_name == {"GREEN BALL": (0,), "BLUE BALL": (1,)} and truth.copies == {0: (2, 3)}


@pytest.mark.parametrize("written", ["counterclockwise", "anticlockwise", " Counter-Clockwise ", "COUNTER-CLOCKWISE"])
def test_a_callers_rotation_is_read_in_any_spelling(written: str) -> None:
    event = replace(HIT, rotation=written)
    (true,) = read_truth(Outcome(env="phyre", objects=(BALL,), events=(event,))).events
    assert true.rotation == "COUNTER-CLOCKWISE"
