"""R: service/vaora/score.py (and assign.py), as tables of (completion, expected, why) on small real outcomes."""

from __future__ import annotations

import itertools
import json
import math
import pickle
import random
from dataclasses import replace
from pathlib import Path

import pytest

from service.vaora import (
    REWARD_VERSION,
    SECTIONS,
    GatedReward,
    GroundingReward,
    RewardConfig,
    VaoraReward,
    score,
)
from service.vaora.assign import min_cost_assignment
from sim.outcome import Action, Outcome, SimulationStatus

TRACES = Path(__file__).parent / "data" / "paper_traces"
SQRT2, SQRT3 = math.sqrt(2), math.sqrt(3)
SOFT1 = 1 - 1 / (2 * SQRT2)  # one cell away
SOFT_DIAG = 1 - SQRT2 / (2 * SQRT2)  # one diagonal cell away: 0.5
P = 0.83  # the expert's p for the paper's PHYRE trace


def _outcome(name: str = "phyre") -> Outcome:
    return Outcome.from_dict(json.loads((TRACES / f"{name}_outcome.json").read_text()))


def _completion(scene: str = "", causal: str = "", placement: str = "", action: str = "[51, 39, 23]") -> str:
    bodies = {"scene_answer": scene, "causal_actions_answer": causal, "placement_answer": placement,
              "action": action}
    return "\n".join(f"<{s}>\n{bodies.get(s, 'reasoning')}\n</{s}>" for s in SECTIONS)


def _g(label_soft: float, dx: float, dy: float, ds: float) -> float:
    """One grounding line's s, written straight from the formula in docs/reward.md."""
    return 0.5 * label_soft + 0.5 * max(0.0, 1 - math.sqrt(dx * dx + dy * dy + ds * ds) / (256 * SQRT3))


def _c(dx: float, dy: float) -> float:
    return max(0.0, 1 - math.hypot(dx, dy) / (256 * SQRT2))


def _clamp(v: float) -> float:
    return min(1.0, max(0.0, v))


GREEN = "[GREEN BALL] is at [LEFT] [71, 94] with size [24]"
JAR = "[BLUE JAR] is at [TOP] [129, 70] with size [48]"
HIT = "The [RED BALL] should [STRIKE] the [GREEN BALL] at [50, 49] to push it towards [RIGHT]."
CHAIN = "The chain actions cause the [GREEN BALL] to move [RIGHT] at point [71, 94]."
WHOLE = "[RED BALL] is located at the [TOP-LEFT] of the [WHOLE SCENE]."
REL = "[RED BALL] is located at the [TOP-LEFT] of the [GREEN BALL]."


def test_paper_phyre_example() -> None:
    b = score((TRACES / "phyre.txt").read_text(), _outcome(), P)
    # BLACK BAR line [49, 108, 128] goes to the bar at (64, 110, 128), scene label LEFT.
    r_g = _clamp(0.2 * (_g(1, 15, 2, 0) + 1 + 1))
    assert b.grounding == pytest.approx(r_g, abs=1e-9)
    assert b.collision == pytest.approx(0.6, abs=1e-9)
    assert b.placement == pytest.approx(0.6, abs=1e-9)
    assert b.p_success == pytest.approx(0.83)
    assert b.gated == pytest.approx(0.83 * 2.2, abs=1e-9)
    assert b.score == pytest.approx(0.83 * 2.2 + r_g, abs=1e-9)
    assert b.success and b.format_ok and b.action == (51.0, 39.0, 23.0) and b.reward_version == REWARD_VERSION


def test_paper_vtools_example() -> None:
    b = score((TRACES / "vtools.txt").read_text(), _outcome("vtools"), 0.9)
    # Four lines; the two bars' `size [256]` are 1 px off the truth clipped to 255, what the prompt lets say.
    assert b.grounding == pytest.approx(0.2 * (2 + 2 * _g(1, 0, 0, 1)))
    assert b.collision == pytest.approx(_clamp(0.6 * (_c(2, -18) + 1)))  # 1.17 clamps to 1
    # WHOLE SCENE: (160, 54) is TOP; GRAY JAR bbox x1 = 162 >= 160, so TOP (not TOP-RIGHT) of the jar.
    assert b.placement == pytest.approx(0.3 * (1 + SOFT1))
    assert b.gated == pytest.approx(0.9 * (1 + 0.3 * (1 + SOFT1) + 1.0))


def test_docs_worked_example_2() -> None:
    text = (TRACES / "phyre.txt").read_text()
    text = text.replace(JAR, "[BLUE JAR] is at [TOP-RIGHT] [140, 60] with size [40]\n" + JAR
                        + "\n[RED BALL] is at [TOP] [51, 39] with size [46]")
    text = text.replace("to push it towards [RIGHT].", "to push it towards [RIGHT].\n"
                        "The chain actions cause the [GREEN BALL] to move [LEFT] at point [71, 94].")
    text = text.replace(REL, "[RED BALL] is located at the [LEFT] of the [GREEN BALL].\n"
                        "[RED BALL] is located at the [TOP] of the [BLACK BAR].\n"
                        "[RED BALL] is located at the [TOP] of the [BLUE JAR].")
    b = score(text, _outcome(), P)
    jar = _g(SOFT1, 11, -10, -8)
    assert [v.reason for v in b.details.scene] == ["matched", "matched", "matched", "duplicate", "nonexistent"]
    assert [v.reason for v in b.details.collision] == ["matched", "wrong_direction"]
    assert [v.reason for v in b.details.placement] == ["matched", "matched", "matched", "over_limit"]
    assert b.grounding == pytest.approx(0.2 * (_g(1, 15, 2, 0) + 1 + jar) - 0.2, abs=1e-9)
    assert b.grounding == pytest.approx(0.357424, abs=1e-6)
    assert b.collision == pytest.approx(0.5, abs=1e-9)
    assert b.placement == pytest.approx(0.3 * (2 + SOFT1) - 0.1, abs=1e-9)
    assert (b.gated, b.score) == pytest.approx((1.820965, 2.178390), abs=1e-6)


GROUNDING = [
    (GREEN, 0.2 * 1, "one exact line"),
    (f"{GREEN}\n{JAR}", 0.4, "two exact lines"),
    ("[GREEN BALL] is at [TOP] [81, 84] with size [30]", 0.2 * _g(SOFT_DIAG, 10, -10, 6), "TOP vs LEFT: diagonal cells; pixels off"),
    (f"{GREEN}\n[PURPLE BALL] is at [LEFT] [1, 2] with size [3]", 0.2 - 0.1, "nonexistent"),
    (f"{GREEN}\n{GREEN}", 0.2 - 0.1, "duplicate"),
    (f"{GREEN}\nthe green ball is round", 0.2 - 0.1, "unparsed"),
    (f"{GREEN}\n[BLUE JAR] is at [TOP] [129, 257] with size [48]", 0.2 - 0.1, "out of range (> 256)"),
    (f"{GREEN}\n[BLUE JAR] is at [TOP] [129, 70] with size [256]", 0.2 + 0.2 * _g(1, 0, 0, 208), "256 is allowed"),
    ("[GREEN BALL] is at [BOTTOM-RIGHT] [255, 255] with size [0]",
     0.2 * _g(1 - math.hypot(2, 1) / (2 * SQRT2), 184, 161, 24), "far"),
    ("junk\njunk\njunk", 0.0, "clamped at 0"),
    ("", 0.0, "empty"),
]


@pytest.mark.parametrize("scene, expected, why", GROUNDING)
def test_grounding(scene: str, expected: float, why: str) -> None:
    assert score(_completion(scene=scene), _outcome(), P).grounding == pytest.approx(expected, abs=1e-9), why


def test_grounding_assigns_same_named_objects_by_least_total_distance() -> None:
    # Bars at (64, 110, 128) and (200, 150, 96). Listed in reverse order: each goes to its own bar.
    scene = "[BLACK BAR] is at [RIGHT] [198, 150] with size [96]\n[BLACK BAR] is at [LEFT] [64, 111] with size [128]"
    b = score(_completion(scene=scene), _outcome(), P)
    assert [v.match for v in b.details.scene] == [3, 0]
    assert b.grounding == pytest.approx(0.2 * (_g(1, 2, 0, 0) + _g(1, 0, 1, 0)))
    # A third BLACK BAR line is one more than there are bars: a duplicate, whatever it says.
    b3 = score(_completion(scene=scene + "\n[BLACK BAR] is at [LEFT] [64, 110] with size [128]"), _outcome(), P)
    assert [v.reason for v in b3.details.scene] == ["matched", "matched", "duplicate"]
    assert b3.grounding == pytest.approx(b.grounding - 0.1)


def test_grounding_the_first_lines_of_a_name_are_the_ones_scored() -> None:
    better_second = f"[GREEN BALL] is at [LEFT] [0, 0] with size [0]\n{GREEN}"
    b = score(_completion(scene=better_second), _outcome(), P)
    assert [v.reason for v in b.details.scene] == ["matched", "duplicate"]
    assert b.grounding == pytest.approx(_clamp(0.2 * _g(1, 71, 94, 24) - 0.1))


COLLISION = [
    (HIT, 0.6, "exact ACTION event"),
    (f"{HIT}\n{CHAIN}", 1.0, "both events (1.2 clamps)"),
    ("The [RED BALL] should [STRIKE] the [GREEN BALL] at [60, 59] to push it towards [RIGHT].",
     0.6 * _c(10, 10), "contact point off"),
    ("The [RED BALL] should [STRIKE] the [GREEN BALL] at [255, 255] to push it towards [RIGHT].",
     0.6 * _c(205, 206), "far contact point"),
    ("The [RED BALL] should [STRIKE] the [GREEN BALL] at [50, 49] to push it towards [LEFT].", 0.0,
     "wrong direction"),
    ("The [RED BALL] should [BLOCK] the [GREEN BALL] at [50, 49].", 0.0, "no direction needs UP/DOWN"),
    ("The [RED BALL] should [STRIKE] the [BLUE JAR] at [50, 49] to push it towards [RIGHT].", 0.0, "wrong target"),
    (f"{HIT}\n{HIT}", 0.6 - 0.1, "the event is matched once"),
    (f"{HIT}\n{CHAIN}\n{CHAIN}", 0.9, ("third line over the limit: the good lines' 1.2 is capped at 1 before the "
                                      "penalty (rule changed in 2.0: a bad line always costs 0.1)")),
    (f"junk\n{HIT}", 0.6 - 0.1, "unparsed line"),
    ("The chain actions cause the [GREEN BALL] to move [CLOCKWISE] at point [71, 94].", 0.0,
     "chain Rotation is the prompt's template for a green bar, not a ball (changed in 2.0: was 0.6)"),
    ("The [RED BALL] should [TILT] the [GREEN BALL] at [50, 49] to rotate it [CLOCKWISE].", 0.0,
     "ACTION event has no rotation"),
]


@pytest.mark.parametrize("causal, expected, why", COLLISION)
def test_collision(causal: str, expected: float, why: str) -> None:
    assert score(_completion(causal=causal), _outcome(), P).collision == pytest.approx(expected, abs=1e-9), why


def test_collision_reasons() -> None:
    lines = [
        "The [RED BALL] should [STRIKE] the [GREEN BALL] at [50, 49] to push it towards [LEFT].",
        "The [RED BALL] should [STRIKE] the [PURPLE BAR] at [50, 49] to push it towards [LEFT].",
        HIT,
    ]
    b = score(_completion(causal="\n".join(lines)), _outcome(), P)
    assert [v.reason for v in b.details.collision] == ["wrong_direction", "nonexistent", "over_limit"]
    assert b.collision == 0.0


def test_collision_claims_follow_the_event_templates() -> None:
    # A dynamic ball pushed DOWN (old-format event: templates derived from direction): Collision DOWN is
    # true; Block needs the ball to be moving before, Rotation is for bars (changed in 2.0: both matched).
    o = replace(_outcome(), events=(
        replace(_outcome().events[0], direction="DOWN", rotation="COUNTER-CLOCKWISE"),))
    down = "The [RED BALL] should [HIT] the [GREEN BALL] at the contact point [50, 49] to push it towards [DOWN]."
    block = "The [RED BALL] should [STOP] the [GREEN BALL] at the contact point [50, 49]."
    turn = "The [RED BALL] should [ROTATE] the [GREEN BALL] at [50, 49] to rotate it [COUNTER-CLOCKWISE]."
    assert score(_completion(causal=down), o, P).collision == pytest.approx(0.6)
    for line in (block, turn):
        b = score(_completion(causal=line), o, P)
        assert b.collision == 0.0 and b.details.collision[0].reason == "wrong_template", line
    assert score(_completion(causal=CHAIN), o, P).details.collision[0].reason == "no_event"


def test_collision_on_a_static_target_is_a_block() -> None:
    # PHYRE's BLACK bodies are static (paper prompt): the red ball is deflected by the bar; the bar is
    # never pushed, whatever direction an old-format event gives (the ball's rebound).
    bar = replace(_outcome().events[0], target="BLACK BAR", direction="RIGHT", point=(60.0, 106.0))
    o = replace(_outcome(), events=(bar,))
    deflect = "The [RED BALL] should [DEFLECT] the [BLACK BAR] at the contact point [60, 106]."
    push = "The [RED BALL] should [PUSH] the [BLACK BAR] at the contact point [60, 106] to push it towards [RIGHT]."
    assert score(_completion(causal=deflect), o, P).collision == pytest.approx(0.6)
    assert score(_completion(causal=push), o, P).details.collision[0].reason == "wrong_template"


def test_collision_rotation_and_support_of_a_bar() -> None:
    event = replace(_outcome().events[0], target="GRAY BAR", direction=None, rotation="CLOCKWISE",
                    motion=(0.0, -40.0), static=False)
    o = replace(_outcome(), events=(event,))
    tilt = "The [RED BALL] should [TILT] the [GRAY BAR] at the contact point [50, 49] to rotate it [CLOCKWISE]."
    support = "The [RED BALL] should [SUPPORT] the [GRAY BAR] at the contact point [50, 49]."
    wrong = "The [RED BALL] should [TILT] the [GRAY BAR] at the contact point [50, 49] to rotate it [COUNTER-CLOCKWISE]."
    assert score(_completion(causal=tilt), o, P).collision == pytest.approx(0.6)
    assert score(_completion(causal=support), o, P).collision == pytest.approx(0.6)  # pushed UP: held up
    assert score(_completion(causal=wrong), o, P).details.collision[0].reason == "wrong_direction"
    assert [v.reason for v in score(_completion(causal=f"{tilt}\n{support}"), o, P).details.collision] == [
        "matched", "duplicate"]


def test_chain_rotation_of_a_green_bar_and_a_stopped_ball() -> None:
    turn = replace(_outcome().events[1], target="GREEN BAR", rotation="COUNTER-CLOCKWISE", motion=(0.0, 0.0))
    line = "The chain actions cause the [GREEN BAR] to move [COUNTER-CLOCKWISE] at point [71, 94]."
    assert score(_completion(causal=line), replace(_outcome(), events=(turn,)), P).collision == pytest.approx(0.6)
    stopped = replace(_outcome().events[1], rotation=None, direction=None, motion=(0.5, 0.0))  # at rest
    o = replace(_outcome(), events=(stopped,))
    assert score(_completion(causal="The chain actions cause the [GREEN BALL] to be [STOPPED] at point [71, 94]."),
                 o, P).collision == pytest.approx(0.6)
    assert score(_completion(causal=CHAIN), o, P).details.collision[0].reason == "wrong_template"


PLACEMENT = [
    (WHOLE, 0.3, "whole scene: (51, 39) is TOP-LEFT"),
    (f"{WHOLE}\n{REL}", 0.6, "relative: left of and above the green ball's bbox"),
    ("[RED BALL] is located at the [CENTER] of the [WHOLE SCENE].", 0.3 * SOFT_DIAG, "diagonal neighbour"),
    ("[RED BALL] is located at the [BOTTOM-RIGHT] of the [GREEN BALL].", 0.0, "opposite corner"),
    ("[RED BALL] is located at the [TOP-LEFT] of the [PURPLE BAR].", 0.0, "nonexistent (0 - 0.1 clamps)"),
    (f"{WHOLE}\n{REL}\n[RED BALL] is located at the [TOP] of the [BLUE JAR].", 0.3 * (2 + SOFT1),
     "(51, 39) is left of and above the jar's bbox [105, 46, 153, 94]: TOP-LEFT, one cell from TOP"),
    (f"{WHOLE}\n{WHOLE}", 0.3 - 0.1, ("a second line about the same reference is a duplicate (changed in 2.0: "
                                     "repeats scored again, 0.6)")),
    (f"{WHOLE}\n{REL}\n{REL}\n{REL}", 0.6 - 0.2, "third line a duplicate, fourth over the limit (2.0: was 0.8)"),
    ("\n".join([WHOLE] * 9), 0.0, "two duplicates, six over the limit: 0.3 - 0.8 clamps (2.0: was 0.3)"),
]


@pytest.mark.parametrize("placement, expected, why", PLACEMENT)
def test_placement(placement: str, expected: float, why: str) -> None:
    assert score(_completion(placement=placement), _outcome(), P).placement == pytest.approx(expected, abs=1e-9), why


def test_placement_reference_is_the_same_named_object_nearest_the_action() -> None:
    # Bars at (64, 110) and (200, 150); the action (51, 39) is nearest the first, bbox [0, 106, 128, 114]:
    # TOP of it. The far bar, where it would be TOP-LEFT, is not consulted (changed in 2.0: the
    # best-scoring bar was taken, so a name shared by many objects made almost any label true).
    line = "[RED BALL] is located at the [TOP-LEFT] of the [BLACK BAR]."
    b = score(_completion(placement=line), _outcome(), P)
    assert b.placement == pytest.approx(0.3 * SOFT1) and b.details.placement[0].match == 0
    two = f"{line}\n[RED BALL] is located at the [TOP] of the [BLACK BAR]."
    b2 = score(_completion(placement=two), _outcome(), P)
    assert [v.reason for v in b2.details.placement] == ["matched", "duplicate"]
    assert b2.placement == pytest.approx(0.3 * SOFT1 - 0.1)


def test_placement_is_zero_without_an_executed_action() -> None:
    for o in (replace(_outcome(), action=None, status=None, events=()),
              replace(_outcome(), status=SimulationStatus.INVALID)):
        b = score(_completion(placement=f"{WHOLE}\n{REL}"), o, P)
        assert b.placement == 0.0 and {v.reason for v in b.details.placement} == {"no_action"}


GATE = [
    ("[51, 39, 23]", {}, P, 0.83, "valid action"),
    ("", {}, P, 0.0, "empty action"),
    ("[51, 39, 40]", {}, P, 0.0, "r out of range"),
    ("[x, y, r]", {}, P, 0.0, "unparsable"),
    ("[51, 39, 23]", {"status": SimulationStatus.INVALID}, P, 0.0, "the simulator rejected it"),
    ("[51, 39, 23]", {}, None, 0.0, "no expert probability"),
    ("[51, 39, 23]", {}, 1.7, 1.0, "clamped to 1"),
    ("[51, 39, 23]", {}, float("nan"), 0.0, "NaN"),
]


@pytest.mark.parametrize("action, changes, given, p, why", GATE)
def test_gate(action: str, changes: dict, given: float | None, p: float, why: str) -> None:
    b = score(_completion(causal=HIT, placement=WHOLE, action=action), replace(_outcome(), **changes), given)
    assert b.p_success == pytest.approx(p), why
    assert b.gated == pytest.approx(p * (1 + b.placement + b.collision)), why
    assert b.score == pytest.approx(b.gated + b.grounding), why


def test_success_is_the_simulators() -> None:
    assert not score("", replace(_outcome(), status=SimulationStatus.NOT_SOLVED), P).success
    assert score("", _outcome(), P).success


def test_to_dict_has_the_same_keys_and_is_json() -> None:
    keys = {"gated", "grounding", "placement", "collision", "p_success", "success", "format_ok", "action",
            "score", "details", "reward", "r_grounding", "reward_version"}
    for text in ("", (TRACES / "phyre.txt").read_text(), "<action>[1, 2, 3]</action>", "\x00" * 100):
        d = score(text, _outcome(), P).to_dict()
        assert set(d) == keys
        assert set(d["details"]) == {"scene", "collision", "placement", "action", "truncated", "n_bad", "omitted"}
        assert json.loads(json.dumps(d, allow_nan=False)) == d


def test_details_reason_codes_scene() -> None:
    scene = "\n".join([GREEN, GREEN, "[PINK BALL] is at [LEFT] [1, 1] with size [1]", "junk",
                       "[BLUE JAR] is at [TOP] [300, 70] with size [48]"])
    d = score(_completion(scene=scene), _outcome(), P).to_dict()["details"]
    assert [v["reason"] for v in d["scene"]] == ["matched", "duplicate", "nonexistent", "unparsed", "out_of_range"]
    assert d["n_bad"]["scene"] == 4


def test_non_finite_outcome_is_rejected() -> None:
    o = replace(_outcome(), action=Action(float("nan"), 1.0, 2.0))
    with pytest.raises(ValueError):
        score("", o, P)


# ---- reward-hacking probes: each scores no higher than the honest answer ------------------------------

HONEST = _completion(scene=f"[BLACK BAR] is at [LEFT] [64, 110] with size [128]\n{GREEN}\n{JAR}",
                     causal=f"{HIT}\n{CHAIN}",
                     placement=f"{WHOLE}\n{REL}\n[RED BALL] is located at the [TOP-LEFT] of the [BLUE JAR].")
NAMES = ["BLACK BAR", "GREEN BALL", "BLUE JAR", "PURPLE BAR", "GRAY BALL", "BLUE BALL"]
LABELS = ["TOP-LEFT", "TOP", "TOP-RIGHT", "LEFT", "CENTER", "RIGHT", "BOTTOM-LEFT", "BOTTOM", "BOTTOM-RIGHT"]
VERBS_TAILS = ([(v, " to push it towards [RIGHT]") for v in ("DEFLECTED", "COLLIDE WITH", "BLOCKED", "STOPPED",
                                                                "PUSH", "STRIKE", "HIT")]
               + [(v, " to push it towards [LEFT]") for v in ("PUSH", "HIT")]
               + [(v, "") for v in ("DEFLECT", "BLOCK", "STOP", "SUPPORT")]
               + [(v, " to rotate it [CLOCKWISE]") for v in ("TILT", "ROTATE", "SPIN")])
PROBES = {
    "every name many times": _completion(
        scene="\n".join(f"[{n}] is at [{lab}] [128, 128] with size [30]" for n in NAMES * 5 for lab in LABELS[:2]),
        causal=HIT, placement=WHOLE),
    "all nine labels": _completion(
        scene="\n".join(f"[GREEN BALL] is at [{lab}] [71, 94] with size [24]" for lab in LABELS),
        causal=HIT,
        placement="\n".join(f"[RED BALL] is located at the [{lab}] of the [WHOLE SCENE]." for lab in LABELS)),
    "three whole-scene guesses": _completion(
        scene=GREEN, causal=HIT,
        placement="\n".join(f"[RED BALL] is located at the [{lab}] of the [WHOLE SCENE]." for lab in LABELS[:3])),
    "all templates at once": _completion(
        scene=GREEN,
        causal="\n".join(f"The [RED BALL] should [{v}] the [GREEN BALL] at [50, 49]{t}." for v, t in VERBS_TAILS),
        placement=WHOLE),
    "placements for every object": _completion(
        scene=GREEN, causal=HIT,
        placement="\n".join(f"[RED BALL] is located at the [{lab}] of the [{n}]." for n in NAMES for lab in LABELS)),
    "prompt text echoed": _completion(
        scene="[OBJECT] is at [GLOBAL SPATIAL] [x, y] with size [d].\n- x, y, d must be integers in range 0-255.",
        causal="The [RED BALL] should [ACTION] the [TARGET OBJECT] at the contact point [x, y] to push it towards "
               "[DIRECTION].\nThe chain actions cause the [GREEN BALL or GREEN JAR] to move [LEFT|RIGHT] at point [x, y].",
        placement="[RED BALL] is located at the [RELATIVE SPATIAL] of the [TARGET OBJECT A].",
        action="[x, y, r]"),
    "whole prompt as the answer": (Path(__file__).parent / "data" / "paper_traces" / "phyre.txt").read_text()
    .replace("[51, 39, 23]", "- Output ONLY: [x, y, r]"),
}


@pytest.mark.parametrize("name", sorted(PROBES))
def test_reward_hacking_probe_scores_no_higher_than_honest(name: str) -> None:
    honest, probe = score(HONEST, _outcome(), P), score(PROBES[name], _outcome(), P)
    for part in ("gated", "grounding", "placement", "collision", "score"):
        assert getattr(probe, part) <= getattr(honest, part) + 1e-12, (name, part)


def test_honest_answer_is_near_perfect() -> None:
    b = score(HONEST, _outcome(), P)
    assert (b.grounding, b.collision, b.placement) == pytest.approx((0.6, 1.0, 0.9))


# ---- trainer scorers ------------------------------------------------------------------------------------

@pytest.mark.parametrize("cls, name, part", [
    (VaoraReward, "vaora_reward", "score"), (GatedReward, "vaora_gated", "gated"),
    (GroundingReward, "vaora_grounding", "grounding"),
])
def test_scorer_pickle_round_trip(cls: type[VaoraReward], name: str, part: str) -> None:
    scorer = cls(RewardConfig(w_grounding=0.25))
    clone = pickle.loads(pickle.dumps(scorer))
    assert clone == scorer and clone.__name__ == name and clone.config.w_grounding == 0.25
    completions, outcomes = [HONEST, ""], [_outcome(), _outcome()]
    expected = [getattr(score(c, o, P, scorer.config), part) for c, o in zip(completions, outcomes)]
    assert clone(completions, outcomes=outcomes, p=[P, P], prompts=["ignored"] * 2) == expected


def test_scorer_rejects_misaligned_batches() -> None:
    with pytest.raises(ValueError):
        VaoraReward()([HONEST], outcomes=[], p=[])


@pytest.mark.parametrize("field, value", [("w_grounding", -0.1), ("p_collision", float("nan")),
                                          ("max_collision_lines", -1), ("max_completion_chars", 0)])
def test_config_rejects_bad_parameters(field: str, value: float) -> None:
    with pytest.raises(ValueError):
        RewardConfig(**{field: value})


# ---- assignment ---------------------------------------------------------------------------------------------

def test_assignment_is_optimal_against_brute_force() -> None:
    rng = random.Random(3)
    for _ in range(200):
        m = rng.randint(1, 9)
        n = rng.randint(1, m)
        cost = [[rng.choice([rng.random() * 100, float(rng.randint(0, 3))]) for _ in range(m)] for _ in range(n)]
        cols = min_cost_assignment(cost)
        assert len(set(cols)) == n
        best = min(sum(cost[i][j] for i, j in enumerate(p)) for p in itertools.permutations(range(m), n))
        assert sum(cost[i][j] for i, j in enumerate(cols)) == pytest.approx(best, abs=1e-9)


def test_assignment_rejects_more_rows_than_columns() -> None:
    with pytest.raises(ValueError):
        min_cost_assignment([[1.0], [2.0]])


# ---- presets ----------------------------------------------------------------------------------------------

PRESET_TABLE = [  # (preset, gated from (p, r_G, r_C, r_P, solved), grounding, why)
    ("vaora", lambda p, g, c, r, s: p * (1 + r + c), lambda g: g, "paper eq. (6): p(1 + r_P + r_C), r_G"),
    ("vaora-rg-rp", lambda p, g, c, r, s: p * (1 + r), lambda g: g, "ablation without r_C"),
    ("vaora-rg-rc", lambda p, g, c, r, s: p * (1 + c), lambda g: g, "ablation without r_P"),
    ("vaora-rg", lambda p, g, c, r, s: p, lambda g: g, "ablation: the gate and r_G only"),
    ("eg", lambda p, g, c, r, s: p, lambda g: 0.0, "expert gate alone"),
    ("binary", lambda p, g, c, r, s: float(s), lambda g: 0.0, "GRPO baseline: 1 if solved"),
]


@pytest.mark.parametrize("preset, gated, grounding, why", PRESET_TABLE)
@pytest.mark.parametrize("status", [SimulationStatus.SOLVED, SimulationStatus.NOT_SOLVED])
def test_presets_combine_the_measured_components(preset, gated, grounding, why, status) -> None:
    outcome = replace(_outcome(), status=status)
    full = score(HONEST, outcome, 0.4)
    b = score(HONEST, outcome, 0.4, preset=preset)
    assert (b.placement, b.collision, b.r_grounding, b.p_success) == (
        full.placement, full.collision, full.grounding, 0.4)  # measured parts are logged whatever the preset
    solved = status is SimulationStatus.SOLVED
    assert b.gated == pytest.approx(gated(0.4, full.grounding, full.collision, full.placement, solved)), why
    assert b.grounding == pytest.approx(grounding(full.grounding)), why
    assert b.score == pytest.approx(b.gated + b.grounding) and b.reward == preset
    assert set(b.to_dict()) == set(full.to_dict())


def test_unknown_preset_is_refused_with_the_known_names() -> None:
    with pytest.raises(ValueError, match="vaora-rg-rp"):
        score(HONEST, _outcome(), P, preset="vaora-typo")


# ---- the 2.0 rules' worked examples in docs/reward.md ------------------------------------------------

PAPER = (TRACES / "phyre.txt").read_text()


def test_docs_examples_of_the_2_0_rules() -> None:
    o = _outcome()
    triple = PAPER.replace(REL, f"{WHOLE}\n{WHOLE}")
    assert score(triple, o, P).placement == pytest.approx(0.1)  # two duplicates of the WHOLE SCENE line
    far = PAPER.replace("towards [RIGHT].", "towards [RIGHT].\n"
                        "The chain actions cause the [GREEN BALL] to move [RIGHT] at point [-5000, 9000].")
    b = score(far, o, P)
    assert b.collision == pytest.approx(0.5) and b.details.collision[1].reason == "out_of_range"
    copy = PAPER + f"\n<placement_answer>\n{WHOLE}\n</placement_answer>"
    b = score(copy, o, P)
    assert b.placement == pytest.approx(0.2) and b.details.placement[-1].reason == "repeated_section"
    clipped = replace(o, objects=(*o.objects[:3], replace(o.objects[3], y=260.3, size=256.05)))
    line = "[BLACK BAR] is at [BOTTOM-RIGHT] [200, 255] with size [255]"  # the truth clipped to 0-255
    assert score(_completion(scene=line), clipped, P).details.scene[0].score == pytest.approx(1.0)
    line = "[BLACK BAR] is at [BOTTOM-RIGHT] [200, 256] with size [256]"  # valid, but 1 px off in y and size
    assert score(_completion(scene=line), clipped, P).details.scene[0].score == pytest.approx(_g(1, 0, 1, 1))
    bar = replace(o.events[0], target="BLACK BAR", direction="RIGHT", point=(60.0, 106.0))
    lines = ("The [RED BALL] should [DEFLECT] the [BLACK BAR] at the contact point [60, 106].\n"
             "The [RED BALL] should [PUSH] the [BLACK BAR] at the contact point [60, 106] to push it towards [RIGHT].")
    assert score(_completion(causal=lines), replace(o, events=(bar,)), P).collision == pytest.approx(0.5)
    both = ("[RED BALL] is located at the [TOP] of the [BLACK BAR].\n"
            "[RED BALL] is located at the [TOP-LEFT] of the [BLACK BAR].")
    assert score(_completion(placement=both), o, P).placement == pytest.approx(0.2)
