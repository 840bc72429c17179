"""The 2.1 truth (what the picture shows), the executed-action rule, vaora-strict and the capped details.

Expected values are worked by hand from the formulas in docs/reward.md, never read from the code.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from service.vaora import SECTIONS, parse, score, score_reasoning
from service.vaora.executed import executed_outcome
from service.vaora.grounding import grounding_score
from service.vaora.truth import TrueObject
from sim.outcome import Action, Event, Outcome, SceneObject, SimulationStatus
from sim.phyre.rollout import simulate

TRACES = Path(__file__).parent / "data" / "paper_traces"
SQRT2, SQRT3 = math.sqrt(2), math.sqrt(3)
SOFT1 = 1 - 1 / (2 * SQRT2)  # one cell away
P = 0.83
STRICT = "vaora-strict"


def _paper() -> Outcome:
    return Outcome.from_dict(json.loads((TRACES / "phyre_outcome.json").read_text()))


def _completion(scene: str = "", causal: str = "", placement: str = "", action: str = "[51, 39, 23]") -> str:
    bodies = {"scene_answer": scene, "causal_actions_answer": causal, "placement_answer": placement,
              "action": action}
    return "\n".join(f"<{s}>\n{bodies.get(s, 'reasoning')}\n</{s}>" for s in SECTIONS)


def _obj(name: str, x: float, y: float, size: float, half_h: float | None = None) -> SceneObject:
    h = size / 2 if half_h is None else half_h
    return SceneObject(name, x, y, size, (x - size / 2, y - h, x + size / 2, y + h), "")


def _g(label_soft: float, d: float) -> float:
    return 0.5 * label_soft + 0.5 * max(0.0, 1 - d / (256 * SQRT3))


# ---- coincident identical objects ---------------------------------------------------------------------

BALL_A = "[BLACK BALL] is at [TOP-LEFT] [50, 50] with size [13]"
BALL_B = "[BLACK BALL] is at [CENTER] [150, 150] with size [13]"
COINCIDENT = Outcome("phyre", (_obj("BLACK BALL", 50, 50, 13), _obj("BLACK BALL", 50, 50, 13),
                               _obj("BLACK BALL", 150, 150, 13)), Action(51, 39, 23), SimulationStatus.SOLVED)


@pytest.mark.parametrize("lines, reasons, r_g, strict, why", [
    ([BALL_A, BALL_A, BALL_B], ["matched", "coincident", "matched"], 0.4, 1.0, "every object, copies too"),
    ([BALL_A, BALL_B], ["matched", "matched"], 0.4, 1.0, "what the picture shows: one ball there"),
    ([BALL_B, BALL_A, BALL_A], ["matched", "matched", "coincident"], 0.4, 1.0, "any order"),
    ([BALL_A, BALL_A, BALL_A, BALL_B], ["matched", "coincident", "duplicate", "matched"], 0.3, 0.9,
     "more repeats than copies: a duplicate"),
    ([BALL_B, BALL_B], ["matched", "duplicate"], 0.1, 0.4, "the lone ball has no copy to repeat"),
])
def test_coincident_copies_neither_score_nor_cost(lines, reasons, r_g, strict, why) -> None:
    text = _completion(scene="\n".join(lines))
    b = score(text, COINCIDENT, P)
    assert [v.reason for v in b.details.scene] == reasons, why
    assert b.grounding == pytest.approx(r_g), why  # 0.2 per distinct object (s = 1), 0.1 per bad line
    # strict: the sum over the 2 distinct objects over 2, less 0.1 per bad line
    assert score(text, COINCIDENT, P, preset=STRICT).grounding == pytest.approx(strict), why
    assert b.to_dict()["details"]["n_bad"]["scene"] == reasons.count("duplicate")


def test_a_coincident_copy_names_its_own_object() -> None:
    b = score(_completion(scene="\n".join([BALL_A, BALL_A])), COINCIDENT, P)
    assert [v.match for v in b.details.scene] == [0, 1]


def test_grounding_is_callable_with_a_plain_list_of_objects() -> None:
    # CRAFT's scene lines: r_G of lines against true objects built by hand, without an Outcome.
    objects = [TrueObject("RED CUBE", 40, 40, 20, "TOP-LEFT", (30, 30, 50, 50), 40, 40, 0, True),
               TrueObject("RED CUBE", 40, 40, 20, "TOP-LEFT", (30, 30, 50, 50), 40, 40, 0, True),
               TrueObject("BLUE CUBE", 200, 200, 20, "BOTTOM-RIGHT", (190, 190, 210, 210), 200, 200, 2, True)]
    lines = parse(_completion(scene="[RED CUBE] is at [TOP-LEFT] [40, 40] with size [20]\n"
                                    "[RED CUBE] is at [TOP-LEFT] [40, 40] with size [20]\n"
                                    "[BLUE CUBE] is at [BOTTOM-RIGHT] [200, 190] with size [20]")).scene
    r_g, verdicts = grounding_score(lines, objects)
    assert [v.reason for v in verdicts] == ["matched", "coincident", "matched"]
    assert r_g == pytest.approx(0.2 * (1 + _g(1, 10)))
    r_s, _ = grounding_score(lines, objects, strict=True)
    assert r_s == pytest.approx((1 + math.exp(-10 / 16)) / 2)


def test_listing_every_object_of_a_real_coincident_scene_scores_full() -> None:
    for task, action in (("00013:015", [0.5, 0.95, 0.2]), ("00019:013", [0.2, 0.95, 0.2])):
        outcome = simulate(task, action)
        every = "\n".join(f"[{o.name}] is at [{o.label}] [{min(o.x, 255)}, {min(o.y, 255)}] with size "
                          f"[{min(o.size, 255)}]" for o in outcome.objects)
        b = score(_completion(scene=every), outcome, P)
        assert {v.reason for v in b.details.scene} <= {"matched", "coincident"}, task
        assert "coincident" in {v.reason for v in b.details.scene}, task
        distinct = len({(o.name, min(o.x, 255), min(o.y, 255), min(o.size, 255)) for o in outcome.objects})
        assert b.grounding == pytest.approx(min(1.0, 0.2 * distinct)), task
        assert score(_completion(scene=every), outcome, P, preset=STRICT).grounding == pytest.approx(1.0), task


# ---- placement references: real centres, visible objects only ---------------------------------------

def _bars(*extra: SceneObject) -> Outcome:
    # A: partly outside the image, real centre (320, 60), clipped (255, 60); B: real centre (195, 60).
    a = SceneObject("BLACK BAR", 320, 60, 150, (245, 56, 395, 64), "")
    b = SceneObject("BLACK BAR", 195, 60, 90, (150, 56, 240, 64), "")
    return Outcome("phyre", (a, b, *extra), Action(250, 60, 5), SimulationStatus.SOLVED)


def test_a_shared_reference_is_the_object_with_the_nearest_real_centre() -> None:
    # Action (250, 60): 70 px from A's real centre, 55 px from B's (A's clipped centre is 5 px away).
    # Relative to B's bbox [150, 56, 240, 64] the action is RIGHT (x > 240, y inside).
    right = "[RED BALL] is located at the [RIGHT] of the [BLACK BAR]."
    b = score(_completion(placement=right, action="[250, 60, 5]"), _bars(), P)
    assert b.details.placement[0].match == 1 and b.placement == pytest.approx(0.3)
    centre = "[RED BALL] is located at the [CENTER] of the [BLACK BAR]."  # true of A only
    assert score(_completion(placement=centre, action="[250, 60, 5]"), _bars(), P).placement == pytest.approx(
        0.3 * SOFT1)


def test_a_body_outside_the_picture_is_no_reference_and_no_object() -> None:
    # C lies wholly above the image, 10 px from the action: not shown, so not the BLACK BAR meant.
    c = SceneObject("BLACK BAR", 250, -20, 40, (230, -24, 270, -16), "")
    right = "[RED BALL] is located at the [RIGHT] of the [BLACK BAR]."
    b = score(_completion(placement=right, action="[250, 60, 5]"), _bars(c), P)
    assert b.details.placement[0].match == 1 and b.placement == pytest.approx(0.3)
    line = "[BLACK BAR] is at [TOP-RIGHT] [250, 0] with size [40]"  # C, clipped: it is no object to match
    b = score(_completion(scene=line, action="[250, 60, 5]"), _bars(c), P)
    assert b.details.scene[0].match in (0, 1)  # matched to a visible bar, not to C (index 2)
    lone = Outcome("phyre", (c,), Action(250, 60, 5), SimulationStatus.SOLVED)
    assert score(_completion(scene=line, action="[250, 60, 5]"), lone, P).details.scene[0].reason == "nonexistent"


def test_true_values_are_clipped_to_what_the_prompt_lets_say() -> None:
    # A's real centre x = 320 and size 150: the prompt's integers end at 255, so [255, 60] is exact.
    line = "[BLACK BAR] is at [TOP-RIGHT] [255, 60] with size [150]"
    b = score(_completion(scene=line), replace(_bars(), objects=_bars().objects[:1]), P)
    assert b.details.scene[0].score == pytest.approx(1.0)
    line = "[BLACK BAR] is at [TOP-RIGHT] [256, 60] with size [150]"  # valid (the paper writes 256), 1 px off
    b = score(_completion(scene=line), replace(_bars(), objects=_bars().objects[:1]), P)
    assert b.details.scene[0].score == pytest.approx(_g(1, 1))


# ---- an event no 2.0 template fitted --------------------------------------------------------------------

def test_a_bar_pushed_down_without_turning_is_a_collision() -> None:
    bar = Event("ACTION", "GREEN BAR", (120.0, 80.0), "DOWN", None, static=False, motion=(0.0, 40.0))
    outcome = replace(_paper(), objects=(_obj("GREEN BAR", 120, 84, 60, 4),), events=(bar,))
    hit = "The [RED BALL] should [HIT] the [GREEN BAR] at the contact point [120, 80] to push it towards [DOWN]."
    b = score(_completion(causal=hit), outcome, P)
    assert b.details.collision[0].reason == "matched" and b.collision == pytest.approx(0.6)
    assert score(_completion(causal=hit), outcome, P, preset=STRICT).collision == pytest.approx(1.0)


# ---- the executed action, also for a caller's outcome --------------------------------------------------

@pytest.mark.parametrize("action, kept, why", [
    ("[51, 39, 23]", True, "the outcome's own action"),
    ("[51.9, 38.2, 22.6]", True, "the same ball after PHYRE's quantisation (1 px, 0.5 px)"),
    ("[60, 39, 23]", False, "another action"),
    ("[51, 39, 30]", False, "another radius"),
    ("", False, "no action"),
    ("[51, 39, 99]", False, "out of range"),
])
@pytest.mark.parametrize("preset", ["vaora", "binary", "eg", STRICT])
def test_a_callers_outcome_scores_only_its_own_action(action, kept, why, preset) -> None:
    reasoning = parse(_completion(placement="[RED BALL] is located at the [TOP-LEFT] of the [WHOLE SCENE].",
                                  action=action))
    outcome = executed_outcome(reasoning, _paper())
    b = score_reasoning(reasoning, outcome, P, preset=preset)
    if kept:
        assert outcome is _paper() or outcome == _paper()
        assert b.gated > 0, why
    else:  # scored as the service scores an action it does not run: nothing executed, gate 0
        assert outcome.action is None and outcome.status is None and outcome.events == (), why
        assert b.gated == 0.0 and b.p_success == 0.0 and b.placement == 0.0, why


@pytest.mark.parametrize("action", ["", "[x, y, r]", "[51, 39, 99]"])
def test_binary_pays_nothing_without_a_valid_action(action: str) -> None:
    b = score(_completion(action=action), _paper(), 1.0, preset="binary")
    assert b.success and b.gated == 0.0  # the outcome is SOLVED, but not by this completion's action


# ---- vaora-strict --------------------------------------------------------------------------------------

def test_strict_on_the_paper_trace() -> None:
    b = score((TRACES / "phyre.txt").read_text(), _paper(), P, preset=STRICT)
    # Scene: the BLACK BAR line is sqrt(15^2 + 2^2) px from the nearer bar (label LEFT, true); the green
    # ball and jar are exact; the far bar is not listed; 4 objects.
    r_g = (math.exp(-math.hypot(15, 2) / 16) + 1 + 1) / 4
    assert b.grounding == pytest.approx(r_g)
    assert b.collision == pytest.approx(1 / 2)  # one exact line of the 2 events
    assert b.placement == pytest.approx(2 / 3)  # two exact lines of 3 references (3 names in the scene)
    assert b.gated == pytest.approx(P * (1 + 2 / 3 + 1 / 2))
    assert b.score == pytest.approx(P * (1 + 2 / 3 + 1 / 2) + r_g) and b.reward == STRICT


@pytest.mark.parametrize("error", [0.5, 1, 5, 20, 100])
def test_strict_pays_for_precision_up_to_the_exact_point(error: float) -> None:
    hit = "The [RED BALL] should [STRIKE] the [GREEN BALL] at [{}, 49] to push it towards [RIGHT]."
    exact = score(_completion(causal=hit.format(50)), _paper(), P, preset=STRICT).collision
    off = score(_completion(causal=hit.format(50 + error)), _paper(), P, preset=STRICT).collision
    assert exact == pytest.approx(0.5) and off == pytest.approx(math.exp(-error / 16) / 2)
    paper = score(_completion(causal=hit.format(50 + error)), _paper(), P).collision
    assert paper == pytest.approx(0.6 * (1 - error / (256 * SQRT2)))


def test_strict_keeps_the_bad_line_rules() -> None:
    hit = "The [RED BALL] should [STRIKE] the [GREEN BALL] at [50, 49] to push it towards [RIGHT]."
    chain = "The chain actions cause the [GREEN BALL] to move [LEFT] at point [71, 94]."  # wrong direction
    b = score(_completion(causal=f"{hit}\n{chain}"), _paper(), P, preset=STRICT)
    assert [v.reason for v in b.details.collision] == ["matched", "wrong_direction"]
    assert b.collision == pytest.approx(0.5 - 0.1)


# ---- the details are capped --------------------------------------------------------------------------

def test_a_megabyte_of_bad_lines_keeps_a_small_breakdown() -> None:
    lines = [f"[PINK BALL] is at [LEFT] [{k % 250}, {k // 250}] with size [3]" for k in range(20_000)]
    text = _completion(scene="\n".join(lines))
    b = score(text, _paper(), P)
    d = b.to_dict()["details"]
    assert len(d["scene"]) == 256 and d["omitted"]["scene"] == 20_000 - 256
    assert d["n_bad"]["scene"] == 20_000 and b.grounding == 0.0
    assert len(json.dumps(b.to_dict())) < 100_000


@pytest.mark.parametrize("expert", ["outcome", "sim", "none"])
@pytest.mark.parametrize("preset", ["vaora", "binary", STRICT])
def test_the_worker_scores_a_callers_outcome_only_for_its_own_action(expert: str, preset: str) -> None:
    from service.vaora import DEFAULT_CONFIG
    from service.work.jobs import ExpertChoice, RewardJob
    from service.work.reward import score_job

    placement = "[RED BALL] is located at the [TOP-LEFT] of the [WHOLE SCENE]."
    for action, paid in (("[51, 39, 23]", True), ("[120, 39, 23]", False), ("", False)):
        job = RewardJob(_completion(placement=placement, action=action), DEFAULT_CONFIG, preset, ExpertChoice(expert),
                        outcome=_paper(), p=P)
        scored = score_job(job)
        assert (scored.breakdown.gated > 0) is paid, (action, preset, expert)
        assert scored.breakdown.grounding == score(_completion(action=action), _paper(), P, preset=preset).grounding
