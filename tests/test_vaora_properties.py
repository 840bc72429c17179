"""Properties of parse + score: total on any text, bounded, monotone in penalties, linear time."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.vaora import SECTIONS, RewardBreakdown, RewardConfig, parse, parse_action, score
from service.vaora import grammar
from sim.outcome import Outcome

TRACES = Path(__file__).parent / "data" / "paper_traces"
OUTCOME = Outcome.from_dict(json.loads((TRACES / "phyre_outcome.json").read_text()))
P = 0.83  # the expert's p for the paper's PHYRE trace
PAPER = (TRACES / "phyre.txt").read_text()
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

TAG_NAMES = list(SECTIONS) + ["think", "answer", "SCENE_ANSWER"]
PIECES = [
    "[GREEN BALL] is at [LEFT] [71, 94] with size [24]",
    "[BLUE JAR] is at [TOP] [129, 70] with size [48]",
    "[PURPLE BAR] is at [LEFT] [1, 2] with size [3]",
    "The [RED BALL] should [STRIKE] the [GREEN BALL] at [50, 49] to push it towards [RIGHT].",
    "The chain actions cause the [GREEN BALL] to move [RIGHT] at point [71, 94].",
    "[RED BALL] is located at the [TOP-LEFT] of the [WHOLE SCENE].",
    "[RED BALL] is located at the [TOP-LEFT] of the [GREEN BALL].",
    "[51, 39, 23]", "[", "]", "<", ">", "\n", " IS AT ", " SHOULD ", "-", "9" * 30, ".",
]
texts = st.one_of(
    st.text(max_size=3000),
    st.binary(max_size=3000).map(lambda b: b.decode("latin-1")),
    st.lists(st.one_of(st.sampled_from(PIECES), st.sampled_from(TAG_NAMES).map(lambda t: f"<{t}>"),
                       st.sampled_from(TAG_NAMES).map(lambda t: f"</{t}>"), st.text(max_size=20)),
             max_size=80).map("".join),
)


def _check(b: RewardBreakdown) -> None:
    assert 0.0 <= b.grounding <= 1.0 and 0.0 <= b.collision <= 1.0 and 0.0 <= b.placement <= 1.0
    assert 0.0 <= b.p_success <= 1.0 and 0.0 <= b.gated <= 3.0 and 0.0 <= b.score <= 4.0
    assert b.score == pytest.approx(b.gated + b.grounding)
    assert b.gated == pytest.approx(b.p_success * (1 + b.placement + b.collision))
    json.dumps(b.to_dict(), allow_nan=False)


@SETTINGS
@given(texts)
def test_total_and_bounded_on_any_text(text: str) -> None:
    b = score(text, OUTCOME, P)
    _check(b)
    assert score(text, OUTCOME, P) == b  # deterministic
    assert parse_action(text) == (b.action if b.details.action == "ok" else None)


@SETTINGS
@given(st.text(max_size=200), st.sampled_from(["scene_answer", "causal_actions_answer", "placement_answer"]))
def test_paper_trace_with_noise_in_one_section(noise: str, section: str) -> None:
    _check(score(PAPER.replace(f"</{section}>", f"{noise}\n</{section}>"), OUTCOME, P))


@pytest.mark.parametrize("text, why", [
    ("", "empty"),
    ("x" * 1_000_000, "1 MB"),
    (PAPER * 500, "1 MB of repeated traces"),
    ("\n".join(["[GREEN BALL] is at [LEFT] [71, 94] with size [24]"] * 10_000), "10,000 lines"),
    ("<scene_answer>\n" + "junk\n" * 10_000 + "</scene_answer>", "10,000 bad lines in a section"),
    ("<action>" * 50_000 + "[1, 2, 3]" + "</action>" * 50_000, "deeply nested tags"),
    ("".join(chr(c) for c in range(0x20, 0x3000)) * 3, "unicode"),
    (bytes(range(256)).decode("latin-1") * 1000, "binary junk"),
    ("\udcff\ud800 lone surrogates <action>[1, 2, 3]</action>", "surrogates"),
])
def test_total_on_hostile_input(text: str, why: str) -> None:
    _check(score(text, OUTCOME, P))


ADVERSARIAL = [  # each builds an input of about n copies of a hostile unit
    lambda n: "<" * n,
    lambda n: "<scene_answer>\n" + "[" * n + "\n</scene_answer>",
    lambda n: "<scene_answer>\n" + ("[A] IS AT " * (n // 10)) + "\n</scene_answer>",
    lambda n: "<scene_answer>\n" + "\n".join("[A B C D E F G H I J K L] is at [TOP TOP TOP] [1, 1, 1, 1]"
                                              for _ in range(n // 60)) + "\n</scene_answer>",
    lambda n: "<causal_actions_answer>\n" + ("THE [RED BALL] SHOULD [HIT] THE " * (n // 32)) + "\n</causal_actions_answer>",
    lambda n: "<causal_actions_answer>\n" + "\n".join(["THE CHAIN ACTIONS CAUSE THE TO TO TO TO"] * (n // 40))
    + "\n</causal_actions_answer>",
    lambda n: "<placement_answer>\n" + "\n".join(["[RED BALL] IS AT OF OF OF OF OF"] * (n // 32)) + "\n</placement_answer>",
    lambda n: "<action>" + "1, " * (n // 3) + "</action>",
    lambda n: "9" * n,
    lambda n: "<a>" * (n // 3),
    lambda n: "<scene_answer>" * (n // 14),
    lambda n: "</scene_answer><scene_answer>" * (n // 29),
    lambda n: "<scene_reasoning>" + "< scene_answer >" * (n // 16),
]


def _calls(run: Callable[[], object]) -> int:
    """Python and C function calls made by `run()`: a count of work that no busy machine changes."""
    count = 0

    def profile(frame: object, event: str, arg: object) -> None:
        nonlocal count
        if event in ("call", "c_call"):
            count += 1

    sys.setprofile(profile)
    try:
        run()
    finally:
        sys.setprofile(None)
    return count


def _cost(text: str) -> int:
    return _calls(lambda: _check(score(text, OUTCOME, P)))


@pytest.mark.parametrize("k", range(len(ADVERSARIAL)))
def test_work_is_linear_on_adversarial_input(k: int) -> None:
    # 8x the input: at most about 8x the calls (a quadratic parser would make 64x). Time itself is a
    # benchmark's business (benchmarks/reward_speed.py times the 1 MB worst cases), not a test's.
    small, large = _cost(ADVERSARIAL[k](20_000)), _cost(ADVERSARIAL[k](160_000))
    assert large <= 10 * small + 200


@pytest.mark.parametrize("line", [
    "[GREEN BALL] is at [LEFT] [7, 9] with size [2] x",  # one malformed line, repeated
    "[GREEN BALL] is at [LEFT] [{}, 9] with size [2]",  # distinct lines of one name: duplicates
    "[PINK BALL {}] is at [LEFT] [7, 9] with size [2]",  # distinct absent names
])
def test_work_is_linear_in_section_lines(line: str) -> None:
    def cost(n: int) -> int:
        text = "<scene_answer>\n" + "".join(line.format(k) + "\n" for k in range(n)) + "</scene_answer>"
        config = RewardConfig(max_completion_chars=len(text))
        return _calls(lambda: score(text, OUTCOME, P, config))

    assert cost(8000) <= 10 * cost(1000)  # 8x the lines: about 8x the calls, far from 64x


BAD_LINES = {
    "scene_answer": "[PINK BALL] is at [LEFT] [1, 2] with size [3]",
    "causal_actions_answer": "not a template",
    "placement_answer": "[RED BALL] is located at the [TOP] of the [PINK BALL].",
}
COMPONENT = {"scene_answer": "grounding", "causal_actions_answer": "collision", "placement_answer": "placement"}


@SETTINGS
@given(st.lists(st.sampled_from(PIECES[:7]), max_size=6), st.sampled_from(sorted(BAD_LINES)),
       st.integers(min_value=1, max_value=4))
def test_monotone_in_bad_lines(lines: list[str], section: str, extra: int) -> None:
    text = PAPER.replace(f"</{section}>", "\n".join(lines) + f"\n</{section}>")
    worse = text.replace(f"</{section}>", "\n".join([BAD_LINES[section]] * extra) + f"\n</{section}>")
    before, after = score(text, OUTCOME, P), score(worse, OUTCOME, P)
    r0, r1 = getattr(before, COMPONENT[section]), getattr(after, COMPONENT[section])
    assert r1 <= r0 and after.score <= before.score
    if 0.0 < r1 and r0 < 1.0:  # neither clamped: each bad line costs exactly w * p = 0.1
        assert r0 - r1 == pytest.approx(0.1 * extra, abs=1e-9)


@SETTINGS
@given(st.lists(st.sampled_from(PIECES), max_size=12).map("\n".join),
       st.sampled_from(["p_grounding", "p_collision", "p_placement"]),
       st.floats(min_value=0.0, max_value=5.0), st.floats(min_value=0.0, max_value=5.0))
def test_monotone_in_penalty_weights(body: str, field: str, p1: float, p2: float) -> None:
    low, high = sorted((p1, p2))
    text = PAPER.replace("</scene_answer>", body + "\n</scene_answer>").replace(
        "</causal_actions_answer>", body + "\n</causal_actions_answer>").replace(
        "</placement_answer>", body + "\n</placement_answer>")
    a = score(text, OUTCOME, P, RewardConfig(**{field: low}))
    b = score(text, OUTCOME, P, RewardConfig(**{field: high}))
    for part in ("grounding", "collision", "placement", "gated", "score"):
        assert getattr(b, part) <= getattr(a, part) + 1e-12


WORDS = st.sampled_from(["GREEN", "BALL", "RED", "OBJECT", "IS", "AT", "TO", "THE", "OF", "SHOULD", "CHAIN",
                         "WHOLE", "SCENE", "BAR", "JAR", "LOCATED", "SIZE", "WITH"])
NAME = st.lists(WORDS, min_size=1, max_size=3).flatmap(
    lambda words: st.sampled_from([" ", "  "]).map(lambda sep: sep.join(words))).flatmap(
    lambda name: st.sampled_from([name, name + " "]))
NUM = st.one_of(st.integers(-300, 300).map(str), st.floats(0, 300, allow_nan=False).map(lambda f: f"{f:.2f}"))
LABEL = st.sampled_from(["TOP-LEFT", "TOP", "top_left", "Centre", "LEFT", "BOTTOM RIGHT", "NOPE", "TOP-TOP"])
VERB = st.sampled_from(["HIT", "PUSH", "BLOCK", "SUPPORT", "TILT", "COLLIDE WITH", "COLLIDE", "SMASH", "HIT WITH"])
TAIL = st.sampled_from(["", " to push it towards [LEFT]", " to push it towards [UP]", " to push it towards [NOPE]",
                        " to rotate it [CLOCKWISE]", " to rotate it [ANTI-CLOCKWISE]", " to rotate it [NOPE]"])


@settings(max_examples=400, deadline=None)
@given(NAME, LABEL, NUM, NUM, NUM, NAME, VERB, TAIL, st.sampled_from(["", "."]),
       st.sampled_from(["at ", "at the contact point ", "at point "]),
       st.sampled_from(["LEFT", "CLOCKWISE", "COUNTER-CLOCKWISE", "NOPE"]), st.sampled_from(["STOPPED", "NOPE"]))
def test_fast_paths_agree_with_token_matcher(name: str, label: str, x: str, y: str, d: str, target: str, verb: str,
                                            tail: str, dot: str, at: str, moved: str, stopped: str) -> None:
    scene = f"[{name}] is at [{label}] [{x}, {y}] with size [{d}]{dot}"
    assert grammar.scene_claim(scene) == grammar._scene_tokens(scene)
    red = f"The [{name}] should [{verb}] the [{target}] {at}[{x}, {y}]{tail}{dot}"
    assert grammar.collision_claim(red) == grammar._collision_tokens(red)
    for chain in (f"The chain actions cause the [{target}] to move [{moved}] at point [{x}, {y}]{dot}",
                  f"The chain actions cause the [{target}] to be [{stopped}] at point [{x}, {y}]{dot}"):
        assert grammar.collision_claim(chain) == grammar._collision_tokens(chain)
    place = f"[{name}] is located at the [{label}] of the [{target}]{dot}"
    assert grammar.placement_claim(place) == grammar._placement_tokens(place)


@SETTINGS
@given(texts)
def test_parse_never_raises_and_keeps_within_caps(text: str) -> None:
    r = parse(text, RewardConfig(max_completion_chars=512))
    assert all(len(line.text) <= 200 for line in r.scene + r.collisions + r.placements)
    assert r.truncated == (len(text) > 512)


def test_scoring_does_not_depend_on_object_order() -> None:
    shuffled = replace(OUTCOME, objects=tuple(reversed(OUTCOME.objects)))
    a, b = score(PAPER, OUTCOME, P), score(PAPER, shuffled, P)
    assert (a.grounding, a.placement, a.collision, a.gated) == pytest.approx((b.grounding, b.placement, b.collision,
                                                                             b.gated))
