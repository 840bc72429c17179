"""Rules of the reward that a mutation of the code would break silently, each pinned by a hand-worked case.

Each expected value is derived here from the rule's statement (the paper's formulas, docs/reward.md), not
read from the scorer: the cases were chosen where a changed operator, constant or branch of the rule
gives a different number (`make mutation`, benchmarks/mutation.md).
"""

from __future__ import annotations


import dataclasses
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import pytest

from service.vaora import SECTIONS, GatedReward, GroundingReward, RewardConfig, VaoraReward, parse, parse_action, score
from service.vaora.breakdown import Details, RewardBreakdown, Verdict
from service.vaora.craft import (
    CRAFT_REWARD_VERSION,
    CraftBreakdown,
    CraftTruth,
    causal,
    final_answer,
    normalize_answer,
    score_craft,
    truth_from_record,
)
from service.vaora.craft import grounding as craft_grounding  # r_G of CRAFT (not service.vaora.grounding)
from service.vaora.executed import CENTRE_TOLERANCE, RADIUS_TOLERANCE, executed_outcome, same_action
from service.vaora.frozen import maker
from service.vaora.grounding import grounding_score
from service.vaora.honest import honest_completion
from service.vaora.labels import normalize_label, soft
from service.vaora.truth import TrueObject, Truth, clip, index_objects, norm_name, on_screen, read_truth
from sim import claims, events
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
    bad_centre = Outcome(env="phyre", objects=(replace(BALL, x=math.nan),))  # its 3x3 label cannot be read
    for outcome in (bad_object, bad_event, bad_centre):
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


# ---- per-line verdicts of the causal and placement sections, and the action's (score._collision, _placement) --

RAN = _ran(Action(50, 40, 10), SimulationStatus.NOT_SOLVED)  # the red ball at (50, 40): TOP-LEFT of all
DOWN_HIT = "The [RED BALL] should [HIT] the [GREEN BALL] at [{}, {}] to push it towards [DOWN]."


def _answer(causal: str = "", placement: str = "", action: str | None = "[50, 40, 10]") -> str:
    return (f"<causal_actions_answer>\n{causal}\n</causal_actions_answer>\n"
            f"<placement_answer>\n{placement}\n</placement_answer>\n"
            + ("" if action is None else f"<action>{action}</action>"))


def test_causal_verdicts_name_their_lines() -> None:
    lines = ["junk", DOWN_HIT.format(100, 90), DOWN_HIT.format(101, 90)]
    b = score(_answer(causal="\n".join(lines)), RAN, 1.0)
    assert [(v.index, v.text, v.reason, v.score, v.match) for v in b.details.collision] == [
        (0, "junk", "unparsed", 0.0, None), (1, lines[1], "matched", 1.0, 0), (2, lines[2], "over_limit", 0.0, None)]
    assert b.collision == pytest.approx(0.6 * 1.0 - 0.1 * 2)  # eq. 4: w_c * c - w_c p_c * n_bad


def test_placement_verdicts_name_their_lines() -> None:
    lines = ["[RED BALL] is located at the [TOP-LEFT] of the [WHOLE SCENE].",
             "[RED BALL] is located at the [BOTTOM-RIGHT] of the [GREEN BALL].",
             "[RED BALL] is located at the [TOP] of the [PURPLE BAR]."]
    b = score(_answer(placement="\n".join(lines)), RAN, 1.0)
    assert [(v.index, v.text, v.reason, v.score, v.match) for v in b.details.placement] == [
        (0, lines[0], "matched", 1.0, None), (1, lines[1], "matched", 0.0, 0),  # opposite corners: soft 0
        (2, lines[2], "nonexistent", 0.0, None)]
    assert b.placement == pytest.approx(0.3 * 1.0 - 0.1 * 1)  # eq. 5


@pytest.mark.parametrize("action, outcome, verdict", [
    ("[50, 40, 10]", RAN, "ok"),
    ("[50, 40, 10]", _ran(Action(50, 40, 10), SimulationStatus.INVALID, ()), "invalid"),
    (None, _ran(None, None, ()), "missing"),
    ("", _ran(None, None, ()), "unparsed"),
    ("[50, 40, 99]", _ran(None, None, ()), "out_of_range"),
    ("[fifty, 40, 10]", _ran(None, None, ()), "unparsed"),
])
def test_the_action_verdict(action: str, outcome: Outcome, verdict: str) -> None:
    assert score(_answer(action=action), outcome, 1.0).details.action == verdict


@pytest.mark.parametrize("preset", ["vaora", "vaora-strict"])
@pytest.mark.parametrize("section, details", [
    ("scene_answer", "scene"), ("causal_actions_answer", "collision"), ("placement_answer", "placement")])
def test_an_earlier_copy_of_a_section_is_one_bad_line_of_that_section(section: str, details: str, preset: str) -> None:
    completion = f"<{section}>\n</{section}>\n" * 2 + "<action>[50, 40, 10]</action>"
    got = score(completion, RAN, 1.0, preset=preset).details
    copy = (-1, f"an earlier <{section}> block (only the last one is read)", "repeated_section", 0.0, None)
    for name in ("scene", "collision", "placement"):
        verdicts = [(v.index, v.text, v.reason, v.score, v.match) for v in getattr(got, name)]
        assert verdicts == ([copy] if name == details else []), name


def test_strict_placement_divides_by_the_references_there_are() -> None:
    """vaora-strict: r_P = sum soft / n, n = min(max lines, 1 + names in the scene) = min(3, 2) here."""
    whole = "[RED BALL] is located at the [TOP-LEFT] of the [WHOLE SCENE]."
    assert score(_answer(placement=whole), RAN, 1.0, preset="vaora-strict").placement == pytest.approx(1 / 2)
    none = RewardConfig(max_placement_lines=0)  # no line can score: n = 0, r_P = 0
    assert score(_answer(placement=whole), RAN, 1.0, none, preset="vaora-strict").placement == 0.0


def test_a_causal_line_takes_the_nearest_fitting_event_and_the_first_of_equals() -> None:
    events = (replace(HIT, point=(100.0, 50.0)), replace(HIT, point=(100.0, 92.0)))
    b = score(_answer(causal=DOWN_HIT.format(100, 90)), replace(RAN, events=events), 1.0)
    (v,) = b.details.collision
    assert (v.match, v.score) == (1, pytest.approx(1 - 2 / (256 * math.sqrt(2))))
    tied = (replace(HIT, point=(100.0, 80.0)), replace(HIT, point=(100.0, 100.0)))
    (v,) = score(_answer(causal=DOWN_HIT.format(100, 90)), replace(RAN, events=tied), 1.0).details.collision
    assert (v.match, v.score) == (0, pytest.approx(1 - 10 / (256 * math.sqrt(2))))


def test_a_causal_line_about_a_scene_object_no_event_touched_is_wrong_target() -> None:
    blue = replace(BALL, name="BLUE BALL", x=200.0, bbox=(190.0, 90.0, 210.0, 110.0))
    line = "The [RED BALL] should [HIT] the [BLUE BALL] at [200, 90] to push it towards [DOWN]."
    (v,) = score(_answer(causal=line), replace(RAN, objects=(BALL, blue)), 1.0).details.collision
    assert v.reason == "wrong_target"


# ---- the verdict cap (score._details, docs/reward.md "Long completions") ----------------------------------

def test_a_section_past_256_lines_keeps_256_verdicts_and_counts_the_rest() -> None:
    green = "[GREEN BALL] is at [CENTER] [100, 100] with size [20]"
    junk = "\n".join(f"junk {k}" for k in range(299))
    b = score(_scene(green + "\n" + junk) + "\n<action>[50, 40, 10]</action>", RAN, 1.0)
    assert (len(b.details.scene), b.details.n_bad, b.details.omitted) == (256, (299, 0, 0), (44, 0, 0))
    assert (b.details.action, b.details.truncated) == ("ok", False) and b.details.scene[0].reason == "matched"
    b = score(_answer(causal="\n".join(f"junk {k}" for k in range(300))), RAN, 1.0)
    assert (len(b.details.collision), b.details.n_bad, b.details.omitted) == (256, (0, 300, 0), (0, 44, 0))
    b = score(_answer(placement="\n".join(f"junk {k}" for k in range(300))), RAN, 1.0)
    assert (len(b.details.placement), b.details.n_bad, b.details.omitted) == (256, (0, 0, 300), (0, 0, 44))
    assert (b.details.action, b.details.truncated) == ("ok", False)
    short = score(_answer(causal="junk"), RAN, 1.0).details
    assert (short.action, short.truncated, short.omitted) == ("ok", False, (0, 0, 0))


def test_score_reads_the_completion_with_the_given_limits() -> None:
    b = score("x" * 100 + _answer(), RAN, 1.0, RewardConfig(max_completion_chars=60))
    assert b.details.truncated and not b.format_ok


# ---- labels (service/vaora/labels.py) ------------------------------------------------------------------

def test_a_label_is_read_up_to_64_characters() -> None:
    assert normalize_label("top left".ljust(64)) == "TOP-LEFT"
    assert normalize_label("top left".ljust(65)) is None


def test_soft_names_the_label_it_cannot_read() -> None:
    with pytest.raises(ValueError, match=r"^not one of the nine labels: 'NOWHERE'$"):
        soft("NOWHERE", "TOP")
    with pytest.raises(ValueError, match=r"^not one of the nine labels: 'ELSEWHERE'$"):
        soft("TOP", "ELSEWHERE")
    assert soft("top left", "bottom_right") == 0.0 and soft("centre", "TOP") == pytest.approx(1 - 1 / (2 * math.sqrt(2)))


# ---- scene verdicts of every kind (grounding.scene_score) ----------------------------------------------

def test_every_scene_verdict_names_its_line_and_scores_nothing_unless_matched() -> None:
    """Two coincident green balls (one stated object with a copy) and a blue one."""
    blue = replace(BALL, name="BLUE BALL", x=200.0, bbox=(190.0, 90.0, 210.0, 110.0), label="RIGHT")
    outcome = Outcome(env="phyre", objects=(BALL, BALL, blue))
    green = "[GREEN BALL] is at [CENTER] [100, 100] with size [20]"
    pink = "[PINK BALL] is at [CENTER] [100, 100] with size [20]"
    lines = [green, green, green, pink, pink, "junk", "[BLUE BALL] is at [RIGHT] [200, 100] with size [20]",
             "[BLUE BALL] is at [RIGHT] [201, 100] with size [20]"]
    b = score(_scene("\n".join(lines)), outcome, None)
    assert [(v.index, v.text, v.reason, v.score, v.match) for v in b.details.scene] == [
        (0, green, "matched", 1.0, 0), (1, green, "coincident", 0.0, 1),  # the copy, once
        (2, green, "duplicate", 0.0, None), (3, pink, "nonexistent", 0.0, None),
        (4, pink, "duplicate", 0.0, None), (5, "junk", "unparsed", 0.0, None), (6, lines[6], "matched", 1.0, 2),
        (7, lines[7], "duplicate", 0.0, None)]  # one blue ball: a second line of it is one too many
    assert b.grounding == max(0.0, min(1.0, 0.2 * 2) - 0.1 * 5) == 0.0  # eq. 3, clamped at 0
    strict = score(_scene("\n".join(lines)), outcome, None, preset="vaora-strict")
    assert [v.reason for v in strict.details.scene] == [v.reason for v in b.details.scene]


def test_strict_scene_lines_of_an_empty_scene_score_zero() -> None:
    b = score(_scene("[GREEN BALL] is at [CENTER] [100, 100] with size [20]"), Outcome(env="phyre", objects=()),
              None, preset="vaora-strict")
    assert b.grounding == 0.0 and b.details.scene[0].reason == "nonexistent"


def test_an_earlier_copy_is_counted_besides_the_lines_of_the_scored_block() -> None:
    line = "[GREEN BALL] is at [CENTER] [100, 100] with size [20]"
    b = score(_scene("junk") + "\n" + _scene(line), Outcome(env="phyre", objects=(BALL,)), None)
    assert [(v.index, v.reason) for v in b.details.scene] == [(0, "matched"), (-1, "repeated_section")]
    assert b.grounding == pytest.approx(0.2 * 1.0 - 0.1)


# ---- parse: limits, the exact layout's pieces, the action's range -----------------------------------------

def test_a_completion_of_exactly_the_cap_is_read_whole() -> None:
    text = _answer()
    assert not parse(text, RewardConfig(max_completion_chars=len(text))).truncated
    cut = parse("<action>[1, 2, 3]</action>" + text, RewardConfig(max_completion_chars=len(text)))
    assert cut.truncated and cut.action == (50.0, 40.0, 10.0)  # the tail is read


def test_lines_past_a_sections_limit_are_unread_failures() -> None:
    lines = [DOWN_HIT.format(100, 90 + k) for k in range(3)]
    places = [f"[RED BALL] is located at the [TOP-LEFT] of the [{n}]." for n in ("WHOLE SCENE", "GREEN BALL",
                                                                                  "BLUE BALL", "RED BAR")]
    r = parse(_answer(causal="\n".join(lines), placement="\n".join(places)))
    assert [(line.index, line.claim is None) for line in r.collisions] == [(0, False), (1, False), (2, True)]
    assert [(line.index, line.claim is None) for line in r.placements] == [(0, False), (1, False), (2, False),
                                                                           (3, True)]
    assert r.failures == (r.collisions[2], r.placements[3])


def test_the_exact_layout_is_cut_at_its_tags() -> None:
    bodies = {"scene_answer": "[GREEN BALL] is at [CENTER] [100, 100] with size [20]", "action": "51, 39, 23"}
    text = "".join(f"<{s}>{bodies.get(s, 'r')}</{s}>" for s in SECTIONS)  # no newline anywhere
    r = parse(text)
    assert r.format_ok and r.action == (51.0, 39.0, 23.0) and r.scene[0].claim.name == "GREEN BALL"
    junk = text.replace("</scene_reasoning><scene_answer>", "</scene_reasoning>x<scene_answer>")
    assert not parse(junk).format_ok  # one character between two sections


@pytest.mark.parametrize("action, error", [
    ("[255, 0, 2]", None), ("[0, 255, 32]", None), ("[255.5, 0, 2]", "out_of_range"), ("[0, -0.5, 2]", "out_of_range"),
    ("[10, 10, 1.9]", "out_of_range"), ("[10, 10, 32.1]", "out_of_range"),
    ("[10, 10, 10]".ljust(200), None), ("[10, 10, 10]".ljust(201), "unparsed"),  # the body's 200-character cap
])
def test_the_action_range_is_closed_and_the_body_capped(action: str, error: str | None) -> None:
    assert parse(f"<action>{action}</action>").action_error == error


# ---- the truth is read once only where the outcome cannot change (truth.truth_of) -------------------------

def test_a_hand_built_outcome_with_a_list_is_read_afresh() -> None:
    objects = [BALL]
    outcome = Outcome(env="phyre", objects=objects, events=())  # type: ignore[arg-type]
    line = _scene("[BLUE BALL] is at [RIGHT] [200, 100] with size [20]")
    assert score(line, outcome, None).details.scene[0].reason == "nonexistent"
    objects.append(replace(BALL, name="BLUE BALL", x=200.0, bbox=(190.0, 90.0, 210.0, 110.0), label="RIGHT"))
    assert score(line, outcome, None).details.scene[0].reason == "matched"


# ---- the positional constructors (service/vaora/frozen.py) -------------------------------------------------

@dataclass(frozen=True, slots=True)
class _Pair:
    left: int
    right: str = "r"


def test_a_maker_builds_what_the_dataclass_builds() -> None:
    make = maker(_Pair)
    built = make(1, "x")
    assert built == _Pair(1, "x") and hash(built) == hash(_Pair(1, "x")) and type(built) is _Pair
    assert (built.left, built.right) == (1, "x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.left = 2  # type: ignore[misc]
    assert make.__name__ == make.__qualname__ == "make__Pair"
    assert make.__doc__ == "_Pair(left, right), built through the slots."


def _dataclass(**fields: type) -> type:
    return dataclasses.make_dataclass("Odd", list(fields.items()), frozen=True, slots=True)


@pytest.mark.parametrize("cls, why", [
    (dict, "not a dataclass"),
    (dataclasses.dataclass(frozen=True)(type("Plain", (), {"__annotations__": {"a": int}})), "no slots"),
    (_dataclass(self=int), "a field named self"), (_dataclass(new=int), "a field named new"),
    (_dataclass(cls=int), "a field named cls"), (_dataclass(set_a=int), "a field named set_*"),
])
def test_a_maker_refuses_what_it_cannot_build(cls: type, why: str) -> None:
    with pytest.raises(TypeError, match=r"^(dict|Plain|Odd) (is not a slotted dataclass without __post_init__|"
                                        r"has a field named like the generated code's own names)$"):
        maker(cls)


def test_a_maker_refuses_a_post_init_it_would_skip() -> None:
    @dataclass(frozen=True, slots=True)
    class Checked:
        a: int

        def __post_init__(self) -> None:
            raise AssertionError

    with pytest.raises(TypeError, match="^Checked is not a slotted dataclass without __post_init__$"):
        maker(Checked)


# ---- CRAFT: the truth of a record, the JSON form (service/vaora/craft.py) --------------------------------------

def test_a_craft_truth_is_read_from_the_records_events() -> None:
    names = {1: "red block", 2: "blue ball", 3: "basket", 4: "gray-cube"}
    events = [("Collision", (1, 2)), ("StartTouching", (2, 4)), ("EndTouching", (1, 4)), ("ContainerEndUp", (3, 2)),
              ("Collision", (1, 9)), ("Collision", (9, 1)), ("Collision", (1,)), ("Collision", (1, 2, 3)),
              ("Start", (1, 2))]
    scene = Outcome(env="craft", objects=())
    truth = truth_from_record(2, scene, names, events)
    assert truth.answer == "2" and truth.objects is scene
    assert truth_from_record(2, scene, names, events[::-1]) == truth  # a skipped event first skips nothing else
    assert truth.contacts == {frozenset({"RED CUBE", "BLUE CIRCLE"}), frozenset({"BLUE CIRCLE", "GRAY CUBE"})}
    assert truth.entered == {"BLUE CIRCLE"}  # ContainerEndUp is [basket, body] (docs/craft.md)


def test_a_craft_breakdown_json_form() -> None:
    b = CraftBreakdown(score=1.5, answer_correct=1.0, grounding=0.5, causal=0.0, answer="2", format_ok=True,
                       reward="answer-rg", causal_verdicts=("true", "false"))
    assert b.to_dict() == {"score": 1.5, "answer_correct": 1.0, "grounding": 0.5, "causal": 0.0, "answer": "2",
                           "format_ok": True, "reward": "answer-rg", "causal_verdicts": ["true", "false"],
                           "reward_version": CRAFT_REWARD_VERSION}


def test_a_trainer_rewards_repr_names_its_class_and_config() -> None:
    assert repr(GatedReward()) == f"GatedReward({RewardConfig()!r})"


# ---- sim/events.py's direction and rotation words -------------------------------------------------------------

@pytest.mark.parametrize("dx, dy, word", [(5, 0, "RIGHT"), (-5, 1, "LEFT"), (0, -5, "UP"), (1, 4, "DOWN"),
                                          (2, 2, None)])  # under 3 px/s: at rest
def test_the_dominant_direction_of_an_image_motion(dx: float, dy: float, word: str | None) -> None:
    assert events.direction(dx, dy) == word


@pytest.mark.parametrize("spin, word", [(0.5, "COUNTER-CLOCKWISE"), (-0.5, "CLOCKWISE"), (0.1, "COUNTER-CLOCKWISE"),
                                        (0.05, None), (-0.05, None)])
def test_the_rotation_of_a_world_spin(spin: float, word: str | None) -> None:
    assert events.rotation(spin) == word  # y-up world: counter-clockwise is positive


# ---- CRAFT causal lines (craft.causal: r = clamp(0.5 true - 0.25 bad, 0, 1), docs/craft.md "Scoring") --------

RUN = CraftTruth(answer="2", objects=Outcome(env="craft", objects=()),
                 contacts=frozenset({frozenset({"RED CUBE", "BLUE CIRCLE"}), frozenset({"BLUE CIRCLE", "GROUND"})}),
                 entered=frozenset({"BLUE CIRCLE"}))
HIT_TRUE = "The [red block] will hit the [blue sphere]."  # synonyms: block is cube, sphere is circle
HIT_TRUE2 = "The [BLUE BALL] will collide with the [floor]."
HIT_FALSE = "The [RED CUBE] will hit the [GROUND]."


def _causal_answer(*lines: str, tag: str = "causal_actions_answer") -> str:
    body = "\n".join(lines)
    return f"<{tag}>\nold\n</{tag}>\n<{tag}>\n{body}\n</{tag}>"


@pytest.mark.parametrize("lines, r, verdicts", [
    ((HIT_TRUE, HIT_TRUE2), 1.0, ("true", "true")),
    ((HIT_TRUE, HIT_FALSE), 0.5 - 0.25, ("true", "false")),
    ((HIT_FALSE,), 0.0, ("false",)),  # clamped at 0
    ((HIT_TRUE, HIT_TRUE2, HIT_TRUE2 + " again"), 1.0 - 0.25, ("true", "true", "over_limit")),
    ((HIT_TRUE, "  the [RED BLOCK]   will HIT the [blue sphere]."), 0.5 - 0.25, ("true", "duplicate")),
    (("whatever", HIT_TRUE), 0.5 - 0.25, ("unparsed", "true")),
    (("The chain actions cause the [RED CUBE] to move [LEFT].", HIT_TRUE), 0.5, ("unchecked", "true")),
    (("The [BLUE BALL] will enter the [BASKET].", HIT_TRUE), 1.0, ("true", "true")),
    (("The [RED CUBE] will enter the [BASKET].",), 0.0, ("false",)),
    (("The [BLUE BALL] will enter the [bucket].",), 0.5, ("true",)),  # bucket is basket
    (("The [BLUE BALL] will enter the [RED CUBE].",), 0.0, ("unchecked",)),  # not a basket: no check
    (("The [RED CUBE] will end up on the [GROUND].", "The [RED CUBE] will move towards the [BLUE BALL]."), 0.0,
     ("unchecked", "unchecked")),
    (("- The [RED CUBE] will slowly move left past the [GROUND].",), 0.0, ("unchecked",)),
])
def test_craft_causal_lines(lines: tuple[str, ...], r: float, verdicts: tuple[str, ...]) -> None:
    got, seen = causal(_causal_answer(*lines), RUN)
    assert (got, seen) == (pytest.approx(r), verdicts)
    assert causal(_causal_answer(*lines, tag="CAUSAL_ACTIONS_ANSWER"), RUN) == (got, seen)  # any case


def test_craft_causal_reads_only_the_last_block_and_nothing_without_one() -> None:
    assert causal("no block at all", RUN) == (0.0, ())
    assert causal(f"<causal_actions_answer>{HIT_TRUE}</causal_actions_answer>", RUN) == (0.5, ("true",))
    assert causal(None, RUN) == (0.0, ())  # type: ignore[arg-type]


def test_craft_causal_pays_in_score_craft_only_with_its_preset() -> None:
    text = _causal_answer(HIT_TRUE, HIT_TRUE2) + "\n<final_answer>2</final_answer>"
    with_causal = score_craft(text, RUN, "answer-rg-causal")
    assert (with_causal.causal, with_causal.causal_verdicts, with_causal.answer_correct) == (1.0, ("true", "true"), 1.0)
    assert with_causal.score == pytest.approx(1.0 + with_causal.grounding + 1.0)
    plain = score_craft(text, RUN, "answer")
    assert (plain.causal, plain.causal_verdicts, plain.grounding, plain.score) == (0.0, (), 0.0, 1.0)


def test_craft_grounding_puts_both_sides_names_in_one_vocabulary() -> None:
    """The scene's `RED BLOCK` is the line's `RED CUBE`: both canonical (block is cube, docs/craft.md)."""
    block = SceneObject(name="red block", x=60.0, y=40.0, size=20.0, bbox=(50.0, 30.0, 70.0, 50.0), label="TOP-LEFT")
    scene = Outcome(env="craft", objects=(block,))
    line = "<scene_answer>\n[RED CUBE] is at [TOP-LEFT] [60, 40] with size [20].\n</scene_answer>"
    assert craft_grounding(line, scene) == pytest.approx(0.2)  # one exact line: w_g * 1 (eq. 3)


# ---- more causal-line cases (score._collision): events that do not fit are passed over --------------------

def test_a_causal_line_looks_past_events_of_another_subject_or_template() -> None:
    chain = Event(subject="CHAIN", target="GREEN BALL", point=(100.0, 90.0), direction="DOWN", rotation=None)
    static = replace(HIT, static=True, templates=("block",), directions=())  # stopped the red ball: Block only
    up = replace(HIT, direction="UP")  # a push the line's DOWN does not state
    for events in ((chain, HIT), (static, HIT), (up, HIT)):
        (v,) = score(_answer(causal=DOWN_HIT.format(100, 90)), replace(RAN, events=events), 1.0).details.collision
        assert (v.reason, v.match, v.score) == ("matched", 1, 1.0), events


def test_an_unmatched_causal_verdict_names_its_line() -> None:
    blue = replace(BALL, name="BLUE BALL", x=200.0, bbox=(190.0, 90.0, 210.0, 110.0))
    lines = [DOWN_HIT.format(100, 90), "The [RED BALL] should [HIT] the [BLUE BALL] at [200, 90] to push it towards [DOWN]."]
    got = score(_answer(causal="\n".join(lines)), replace(RAN, objects=(BALL, blue)), 1.0).details.collision
    assert [(v.index, v.text, v.reason, v.score, v.match) for v in got] == [
        (0, lines[0], "matched", 1.0, 0), (1, lines[1], "wrong_target", 0.0, None)]


def test_an_unknown_tag_ending_in_x_is_still_unknown() -> None:
    assert not parse(_layout().replace("\nx\n</SCENE_ANSWER>", "\n<ACTIONX>\n</SCENE_ANSWER>")).format_ok


# ---- sim/claims.py: the verbs of a set of families, for reports -------------------------------------------

def test_the_verbs_of_families_follow_the_prompts_lists() -> None:
    assert claims.verbs("ACTION", ("support", "block")) == ("SUPPORT", "DEFLECT", "BLOCK", "STOP")
    assert claims.verbs("CHAIN", ("collision", "rotation", "block")) == (
        "MOVE", "BE STOPPED", "BE DEFLECTED", "BE BLOCKED")  # MOVE once: move [DIR] and move [ROT]
    assert claims.verbs("ACTION", ("nothing",)) == () and claims.verbs("CHAIN", ("support",)) == ()


# ---- sim/claims.py: which directions and rotations are true of a motion (its docstring's rule) ---------------

@pytest.mark.parametrize("motion, expected", [
    (None, ()), ((2.9, 0.0), ()), ((math.nan, 0.0), ()), ((math.inf, 0.0), ()),
    ((3.0, 0.0), ("RIGHT",)), ((-3.0, 0.0), ("LEFT",)), ((0.0, 3.0), ("DOWN",)), ((0.0, -3.0), ("UP",)),  # 3 px/s moves
    ((3.0, 4.0), ("RIGHT", "DOWN")), ((-4.0, -3.0), ("LEFT", "UP")),  # within 60 degrees of both
    ((2.0, 4.0), ("DOWN",)), ((4.0, -2.0), ("RIGHT",)),  # 63 degrees off the other axis
    ((4.0, math.sqrt(48)), ("RIGHT", "DOWN")), ((math.sqrt(48), -4.0), ("RIGHT", "UP")),  # exactly 60: still true
    ((1.5, 1.5 * math.sqrt(3)), ("RIGHT", "DOWN")),  # speed exactly 3 px/s
])
def test_the_directions_true_of_a_motion(motion, expected: tuple[str, ...]) -> None:
    assert claims.directions(motion) == expected


@pytest.mark.parametrize("motion, expected", [
    (None, None), ((2.0, 2.0), None), ((3.0, 0.0), "RIGHT"), ((-3.0, 0.0), "LEFT"), ((0.0, 3.0), "DOWN"),
    ((0.0, -3.0), "UP"), ((4.0, 4.0), "RIGHT"), ((-4.0, 4.0), "LEFT"), ((3.0, -4.0), "UP"), ((3.0, 4.0), "DOWN"),
])
def test_the_dominant_direction_of_a_motion(motion, expected: str | None) -> None:
    assert claims.dominant(motion) == expected  # ties go to the horizontal axis


@pytest.mark.parametrize("spin, expected", [
    (0.1, "COUNTER-CLOCKWISE"), (-0.1, "CLOCKWISE"), (0.0999, None), (-0.0999, None), (math.nan, None), (0.0, None),
])
def test_the_rotation_of_a_spin(spin: float, expected: str | None) -> None:
    assert claims.rotation(spin) == expected


@pytest.mark.parametrize("name, bar", [
    ("GRAY BAR", True), ("gray bar", True), ("BAR", True), ("BARREL", False), ("BAR BALL", False), ("", False),
    ("   ", False),
])
def test_a_bar_is_a_name_whose_last_word_is_bar(name: str, bar: bool) -> None:
    assert claims.is_bar(name) is bar


# ---- the honest completion (service/vaora/honest.py) states the outcome in the prompt's templates ----------

TRACES = Path(__file__).parent / "data" / "paper_traces"


@pytest.mark.parametrize("env, red", [("phyre", "RED BALL"), ("vtools", "RED OBJECT")])
def test_the_honest_completion_reads_back_as_the_outcome(env: str, red: str) -> None:
    outcome = Outcome.from_dict(json.loads((TRACES / f"{env}_outcome.json").read_text()))
    text = honest_completion(outcome)
    r = parse(text)
    a = outcome.action
    assert r.format_ok and r.action == (a.x, a.y, a.r) and r.action_error is None
    assert all(line.text.startswith(f"[{red}] is located at the [") for line in r.placements)
    assert "<scene_reasoning>\n(reasoning)\n</scene_reasoning>" in text
    b = score(text, outcome, 1.0)
    verdicts = (*b.details.scene, *b.details.collision, *b.details.placement)
    assert all(v.reason in ("matched", "coincident") for v in verdicts)
    assert all(v.score == 1.0 for v in verdicts if v.reason == "matched")


def test_the_honest_line_of_a_push_names_the_horizontal_direction_first() -> None:
    push = replace(HIT, directions=("DOWN", "RIGHT"), templates=("collision",), motion=None)
    text = honest_completion(replace(RAN, events=(push,)))
    assert "to push it towards [RIGHT]." in text
    left = replace(HIT, directions=("UP", "LEFT"), templates=("collision",), motion=None)
    assert "to push it towards [LEFT]." in honest_completion(replace(RAN, events=(left,)))
    down = replace(HIT, directions=("DOWN",), templates=("collision",))
    assert "to push it towards [DOWN]." in honest_completion(replace(RAN, events=(down,)))


def test_the_honest_completion_of_nothing_executed_has_an_empty_action() -> None:
    text = honest_completion(_ran(None, None, ()))
    assert "<action>\n\n</action>" in text and "<placement_answer>\n\n</placement_answer>" in text


# ---- CRAFT answers (craft.normalize_answer, score_craft; docs/craft.md "Scoring") ---------------------------

@pytest.mark.parametrize("text, normal", [
    (None, None), ("   ", None), ("x" * 65, None), ("x" * 64, "x" * 64),
    (" 'Yes.' ", "true"), ("No", "false"), ("True", "true"), ("ten", "10"), ("Zero", "0"), ("7", "7"),
    ("the answer is 'red'", "red"), ("An orange", "orange"), ("grey", "gray"),
    ("blocks", "cube"), ("Spheres", "circle"), ("floors", "ground"),  # a plural's s dropped, synonyms mapped
    ("tent", "tent"),  # a word of its own, not "ten" without its t
    ("red blue", None), ("red,blue", None), ("red/blue", None), ("r2d2", None),
])
def test_a_craft_answer_in_crafts_words(text: str | None, normal: str | None) -> None:
    assert normalize_answer(text) == normal


def test_score_craft_reports_the_answer_as_written_and_names_an_unknown_preset() -> None:
    b = score_craft("<final_answer>  Two  </final_answer>", RUN, "answer")
    assert (b.answer, b.format_ok, b.answer_correct, b.score, b.reward) == ("Two", True, 1.0, 1.0, "answer")
    long = score_craft(f"<final_answer>{'x' * 80}</final_answer>", RUN, "answer")
    assert long.answer == "x" * 64 and long.answer_correct == 0.0
    none = score_craft(None, RUN, "answer")  # type: ignore[arg-type]
    assert (none.answer, none.format_ok, none.score) == (None, False, 0.0)
    assert final_answer(None) is None  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^reward: unknown CRAFT preset 'nope'; known: answer, answer-rg, "
                                         r"answer-rg-causal$"):
        score_craft("", RUN, "nope")


def test_craft_grounding_reads_past_an_unparsed_scene_line() -> None:
    block = SceneObject(name="red block", x=60.0, y=40.0, size=20.0, bbox=(50.0, 30.0, 70.0, 50.0), label="TOP-LEFT")
    line = "<scene_answer>\njunk\n[RED CUBE] is at [TOP-LEFT] [60, 40] with size [20].\n</scene_answer>"
    scene = Outcome(env="craft", objects=(block,))
    assert craft_grounding(line, scene) == pytest.approx(0.2 - 0.1)
    b = score_craft(line + "<final_answer>2</final_answer>", replace(RUN, objects=scene), "answer-rg")
    assert (b.grounding, b.score) == (pytest.approx(0.1), pytest.approx(1.0 + 0.1))  # the total adds r_G
