"""service/vaora/craft.py: the CRAFT answer rule, r_G on the initial scene, causal lines, presets."""

from __future__ import annotations

import os
import pickle
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from service.vaora.config import DEFAULT_CONFIG
from service.vaora.craft import (
    CRAFT_PRESETS,
    CRAFT_REWARD_VERSION,
    CraftTruth,
    answer_correct,
    causal,
    normalize_answer,
    score_craft,
    truth_from_record,
)
from sim.craft.questions import QuestionTextError, prompt_text
from sim.outcome import Outcome, SceneObject

ROOT = Path(__file__).resolve().parents[1]
PAPER_VARIABLE = "VAORA_PAPER_TEX"  # the paper's LaTeX source, for the prompt's byte identity


def _obj(name: str, x: float, y: float, size: float) -> SceneObject:
    return SceneObject(name=name, x=x, y=y, size=size, bbox=(x - size / 2, y - size / 2, x + size / 2, y + size / 2),
                       label="CENTER")


SCENE = Outcome(env="craft", objects=(
    _obj("RED CUBE", 60, 40, 20), _obj("BLUE CIRCLE", 200, 50, 16), _obj("BLACK BASKET", 128, 220, 30),
))
NAMES = {3: "RED CUBE", 2: "BLUE CIRCLE", 1: "BLACK BASKET", 0: "BLACK GROUND"}
TRUTH = truth_from_record("True", SCENE, NAMES, [("Collision", (3, 2)), ("ContainerEndUp", (1, 2)),
                                                  ("StartTouching", (3, 0))])


def answer(a: str) -> str:
    return f"<scene_reasoning>x</scene_reasoning><final_answer>{a}</final_answer>"


@pytest.mark.parametrize(("text", "truth", "expected", "why"), [
    ("true", "True", 1.0, "the prompt's lower case"),
    ("True.", "True", 1.0, "punctuation"),
    ("Yes", "True", 1.0, "yes is true"),
    ("false", "True", 0.0, "wrong"),
    ("2", "2", 1.0, "digits"),
    ("two", "2", 1.0, "a number word"),
    ("3", "2", 0.0, "wrong count"),
    ("Blue", "blue", 1.0, "case"),
    ('"blue"', "blue", 1.0, "quotes"),
    ("block", "cube", 1.0, "CRAFT's synonym"),
    ("ball", "circle", 1.0, "the prompt's BALL"),
    ("grey", "gray", 1.0, "spelling"),
    ("the triangle", "triangle", 1.0, "an article"),
    ("true or false", "True", 0.0, "two candidates"),
    ("0, 1, 2", "1", 0.0, "a list"),
    ("red blue", "red", 0.0, "two colours"),
    ("", "True", 0.0, "empty"),
])
def test_answer_table(text: str, truth: str, expected: float, why: str) -> None:
    assert answer_correct(answer(text), truth) == expected, why


def test_last_final_answer_block_counts() -> None:
    assert answer_correct(answer("false") + answer("true"), "True") == 1.0
    assert answer_correct(answer("true") + answer("false"), "True") == 0.0
    assert answer_correct("true", "True") == 0.0  # no block: nothing to read
    assert normalize_answer(None) is None


def test_grounding_reuses_phyre_r_g_with_craft_names() -> None:
    exact = "<scene_answer>\n[RED BLOCK] is at [TOP-LEFT] [60, 40] with size [20].\n</scene_answer>" + answer("true")
    r = score_craft(exact, TRUTH, "answer-rg")
    assert r.answer_correct == 1.0
    # one exact line (true label, zero distance) scores s = 1, so r_G = w_g * 1 (paper eq. 3)
    assert r.grounding == pytest.approx(DEFAULT_CONFIG.w_grounding)
    far = exact.replace("[60, 40]", "[250, 250]")
    assert score_craft(far, TRUTH, "answer-rg").grounding < r.grounding
    ghost = exact.replace("RED BLOCK", "GREEN TRIANGLE")
    assert score_craft(ghost, TRUTH, "answer-rg").grounding == 0.0
    assert score_craft(exact, TRUTH, "answer").grounding == 0.0
    assert score_craft(exact, TRUTH, "answer").score == 1.0


def test_causal_lines_against_the_run() -> None:
    def lines(*ls: str) -> str:
        return "<causal_actions_answer>\n" + "\n".join(ls) + "\n</causal_actions_answer>"

    r, v = causal(lines("The [RED CUBE] will HIT the [BLUE BALL] at point [80, 60]."), TRUTH)
    assert (r, v) == (0.5, ("true",))
    r, v = causal(lines("The [BLUE CIRCLE] will end at [BOTTOM] location [128, 220] or enter the [BASKET]."), TRUTH)
    assert v == ("true",) and r == 0.5
    r, v = causal(lines("The [RED CUBE] will HIT the [BLACK BASKET] at point [1, 1]."), TRUTH)
    assert (r, v) == (0.0, ("false",))
    r, v = causal(lines("The chain actions cause the [RED CUBE] to move [LEFT] at point [3, 4]."), TRUTH)
    assert v == ("unchecked",) and r == 0.0


def test_padding_never_pays() -> None:
    true_line = "The [RED CUBE] will HIT the [BLUE CIRCLE] at point [80, 60]."
    one = f"<causal_actions_answer>\n{true_line}\n</causal_actions_answer>"
    many = "<causal_actions_answer>\n" + "\n".join([true_line] * 30) + "\n</causal_actions_answer>"
    assert causal(many, TRUTH)[0] < causal(one, TRUTH)[0]
    every_pair = "<causal_actions_answer>\n" + "\n".join(
        f"The [{a}] will HIT the [{b}] at point [1, 1]." for a in NAMES.values() for b in NAMES.values()
    ) + "\n</causal_actions_answer>"
    assert causal(every_pair, TRUTH)[0] <= causal(one, TRUTH)[0]
    scene = "<scene_answer>\n" + "\n".join(
        f"[{n}] is at [CENTER] [{x}, {y}] with size [20]." for n in NAMES.values() for x in range(0, 256, 64)
        for y in range(0, 256, 64)) + "\n</scene_answer>"
    assert score_craft(scene + answer("true"), TRUTH).grounding == 0.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from(["true", "false", "yes", "no", "0", "1", "2", "red", "cube", "circle"]),
                min_size=2, max_size=6))
def test_listing_candidates_never_pays(candidates: list[str]) -> None:
    for sep in (", ", " or ", " / ", " "):
        assert answer_correct(answer(sep.join(candidates)), "True") == 0.0


@given(st.text(max_size=300))
@settings(max_examples=100, deadline=None)
def test_any_text_scores_in_range(text: str) -> None:
    for preset in CRAFT_PRESETS:
        r = score_craft(text, TRUTH, preset)
        assert 0.0 <= r.score <= 3.0 and r.reward_version == CRAFT_REWARD_VERSION


def test_unknown_preset_is_named() -> None:
    with pytest.raises(ValueError, match="answer-rg"):
        score_craft("", TRUTH, "nope")


def test_truth_pickles() -> None:
    assert pickle.loads(pickle.dumps(TRUTH)) == TRUTH
    assert isinstance(TRUTH, CraftTruth)


def _appendix_prompt() -> str:
    path = Path(os.environ.get(PAPER_VARIABLE, ROOT.parent / "shared" / "paper" / "vaora-paper.tex"))
    assert path.exists(), f"set {PAPER_VARIABLE} to the paper's .tex (looked at {path})"
    tex = path.read_text(encoding="utf-8")
    start = tex.index(r"\label{prompt-Craft-VQA}")
    m = re.compile(r"\\begin\{lstlisting\}\[[^\]]*\]\n(.*?)\\end\{lstlisting\}", re.S).search(tex, start)
    assert m is not None
    return m.group(1)


def test_prompt_is_the_appendix_with_the_question() -> None:
    q = "How many objects enter the basket?"
    appendix = _appendix_prompt()
    assert prompt_text(q).encode() == appendix.replace("<QUESTION_TEXT>", q).encode()
    assert f"Question: {q}\n" in prompt_text(q) and "<image>" in prompt_text(q)
    for bad in ("", "a\nb", "x" * 2000):
        with pytest.raises(QuestionTextError):
            prompt_text(bad)
