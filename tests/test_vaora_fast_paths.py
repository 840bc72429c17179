"""The shortcuts of parse + score give the breakdowns of a straightforward reading, bit for bit.

The reference below reads every completion the long way: the tag scan and the backward block pass
for every layout (no split of the prompt's exact layout), the token matcher for every line (no
regex fast paths, no `size` exit), each line parsed on its own (no sharing of repeated lines), and
the truth read afresh from a new Outcome object each time (no `Outcome.derived`). Hypothesis draws
completions around the prompt's layout and the dev outcomes; every field must be equal.
"""

from __future__ import annotations

import importlib
import json
import pickle
from dataclasses import FrozenInstanceError, fields, replace
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from service.vaora import (
    DEFAULT_CONFIG,
    REWARD_PRESETS,
    SECTIONS,
    Line,
    Reasoning,
    RewardBreakdown,
    RewardConfig,
    SceneClaim,
    Verdict,
    grammar,
    parse,
    score,
    score_reasoning,
)
from service.vaora.frozen import maker
from service.vaora.honest import honest_completion
from service.vaora.truth import TrueObject, read_truth, truth_of
from sim.labels import LABEL_CELLS
from sim.outcome import Outcome, SimulationStatus

parsing = importlib.import_module("service.vaora.parse")  # the module (the package exports the function)

DATA = Path(__file__).parent / "data"
TRACES = DATA / "paper_traces"
BASE = [Outcome.from_dict(json.loads((TRACES / f"{name}_outcome.json").read_text())) for name in ("phyre", "vtools")]
BASE += [Outcome.from_dict(d) for d in json.loads((DATA / "claim_outcomes.json").read_text())]
OUTCOMES = [variant for o in BASE for variant in (
    o, replace(o, status=SimulationStatus.INVALID), replace(o, action=None), replace(o, status=SimulationStatus.NOT_SOLVED),
    replace(o, objects=(*o.objects, *o.objects[:1])),  # two objects of one name
)]
PAPER = [(TRACES / f"{name}.txt").read_text() for name in ("phyre", "vtools")]
CONFIGS = [DEFAULT_CONFIG, RewardConfig(max_collision_lines=0, max_placement_lines=1),
           RewardConfig(max_completion_chars=700), RewardConfig(w_grounding=0.5, p_collision=0.0, max_collision_lines=5)]
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---- the reference -------------------------------------------------------------------------------------

def reference_parse(completion: str, config: RewardConfig = DEFAULT_CONFIG) -> Reasoning:
    """`parse` the long way (see the module docstring)."""
    text = completion if isinstance(completion, str) else ""
    truncated = len(text) > config.max_completion_chars
    if truncated:
        text = text[-config.max_completion_chars:]
    tags = parsing._tags(text)
    blocks = parsing._blocks(tags)

    def lines(name: str, matcher, limit: int | None) -> tuple[Line, ...]:
        found = blocks.get(name)
        out: list[Line] = []
        for raw in (text[found[0][0]:found[0][1]] if found else "").splitlines():
            stripped = raw.strip()
            if stripped:
                claim = None if limit is not None and len(out) >= limit else matcher(stripped)
                out.append(Line(len(out), stripped[:200], claim))
        return tuple(out)

    found = blocks.get("action")
    action, error = parsing._action(text[found[0][0]:found[0][1]] if found else None)
    return Reasoning(
        scene=lines("scene_answer", grammar._scene_tokens, None),
        collisions=lines("causal_actions_answer", grammar._collision_tokens, config.max_collision_lines),
        placements=lines("placement_answer", grammar._placement_tokens, config.max_placement_lines),
        action=action, action_error=error, format_ok=not truncated and parsing._format_ok(text, tags),
        truncated=truncated,
        extra_blocks=tuple(max(0, len(blocks.get(name, ())) - 1) for name in parsing.ANSWER_SECTIONS),
    )


def reference_score(completion: str, outcome: Outcome, p: float | None, config: RewardConfig = DEFAULT_CONFIG,
                    preset: str = "vaora") -> RewardBreakdown:
    """`score` the long way: the reference parse, and the truth of a new Outcome object."""
    return score_reasoning(reference_parse(completion, config), replace(outcome), p, config, preset)


def _same(text: str, outcome: Outcome, p: float | None, config: RewardConfig, preset: str) -> None:
    assert parse(text, config) == reference_parse(text, config)
    fast = score(text, outcome, p, config, preset)
    assert fast == reference_score(text, outcome, p, config, preset)
    assert fast.to_dict() == reference_score(text, outcome, p, config, preset).to_dict()
    assert score(text, outcome, p, config, preset) == fast  # the outcome's truth, now kept, reads the same


# ---- completions around the prompt's layout ------------------------------------------------------------

NAMES = sorted({o.name for o in BASE[0].objects + BASE[1].objects} | {"RED BALL", "RED OBJECT", "PINK BALL", "WHOLE SCENE"})
LABELS = [*LABEL_CELLS, "top_left", "Centre", "NOPE"]
NUMBER = st.one_of(st.integers(-20, 280).map(str), st.floats(-5, 300, allow_nan=False).map(lambda f: f"{f:.3f}"),
                   st.sampled_from(["256", "0", "-0", "1e3", "9" * 30]))
VERBS = ["STRIKE", "HIT", "PUSH", "BLOCK", "DEFLECT", "SUPPORT", "TILT", "COLLIDE WITH", "SMASH"]
TAILS = ["", " to push it towards [RIGHT]", " to push it towards [DOWN]", " to rotate it [CLOCKWISE]",
         " to rotate it [COUNTER-CLOCKWISE]"]
LINE = st.one_of(
    st.builds("[{}] is at [{}] [{}, {}] with size [{}]".format, st.sampled_from(NAMES), st.sampled_from(LABELS),
              NUMBER, NUMBER, NUMBER),
    st.builds("The [{}] should [{}] the [{}] at [{}, {}]{}.".format, st.sampled_from(["RED BALL", "RED OBJECT"]),
              st.sampled_from(VERBS), st.sampled_from(NAMES), NUMBER, NUMBER, st.sampled_from(TAILS)),
    st.builds("The chain actions cause the [{}] to {} at point [{}, {}].".format, st.sampled_from(NAMES),
              st.sampled_from(["move [RIGHT]", "move [LEFT]", "move [CLOCKWISE]", "be [STOPPED]"]), NUMBER, NUMBER),
    st.builds("[{}] is located at the [{}] of the [{}].".format, st.sampled_from(["RED BALL", "RED OBJECT"]),
              st.sampled_from(LABELS), st.sampled_from(NAMES)),
    st.sampled_from(["[PINK BALL] is at the left, roughly", "It will roll away.", "[GREEN BALL] is at [LEFT] [71px, 94 px]"
                     " with size [24 pixels]", "- [GREEN BALL] is at the LEFT [71, 94], size 24", "[51, 39, 23]",
                     "[A B C] is at [TOP TOP] [1, 1, 1, 1]", "ſize", "x < y", "</scene_answer>"]),
    st.text(max_size=40),
)
# Line edits that keep a line's meaning or break it: case, brackets, bullets, spaces, units.
EDIT = st.sampled_from([str, str.upper, str.lower, lambda s: s.replace("[", ""), lambda s: "1. " + s,
                        lambda s: s.replace(" ", "  ", 1), lambda s: s.replace("]", "] px", 1), lambda s: s + " "])
BODY = st.lists(st.tuples(LINE, EDIT).map(lambda pair: pair[1](pair[0])), max_size=8).map("\n".join)
# Tag spellings: plain (the fast path), padded or upper case (the scan), or a different name.
SPELL = st.sampled_from(["<{}>", "<{}>", "<{}>", "< {}>", "<{} >", "<{}\t>", "<{}>", "upper"])
# Between sections: blank or stray quotes (the format holds), text, or another tag (it does not).
GAP = st.sampled_from([" \n\n", '"', "```", "text", "Sure! ", "\nDone.", "<b>", "<think>x</think>", "<"])


@st.composite
def layouts(draw: st.DrawFn) -> str:
    """The seven sections (some missing, repeated or out of order), bodies of template lines."""
    names = list(SECTIONS)
    if draw(st.booleans()):
        names = draw(st.lists(st.sampled_from(SECTIONS), max_size=10))
    plain = draw(st.booleans())  # every tag as the prompt writes it: the layout the split reads
    parts = [draw(GAP) if draw(st.integers(0, 3)) == 0 else ""]
    for name in names:
        if name.endswith("reasoning"):
            body = draw(st.sampled_from(["reasoning", "as in <scene_answer> above", "x" * 50, ""]))
        elif name == "action":
            body = draw(st.sampled_from(["[51, 39, 23]", "[160, 54, 25]", "51, 39", "[300, 1, 1]", "[1.5, 2.5, 3.5]"]))
        else:
            body = draw(BODY)
        spelling = "<{}>" if plain else draw(SPELL)
        opening = f"<{name.upper()}>" if spelling == "upper" else spelling.format(name)
        closing = opening.replace("<", "</", 1) if plain or draw(st.integers(0, 5)) else f"</{name}>"
        parts.append(f"{opening}\n{body}\n{closing}")
        parts.append(draw(GAP) if draw(st.integers(0, 3)) == 0 else "\n")
    return "".join(parts)


def _mutated_honest(draw: st.DrawFn, outcome: Outcome) -> str:
    text = honest_completion(outcome)
    section = draw(st.sampled_from(["scene_answer", "causal_actions_answer", "placement_answer"]))
    start = text.index(f"<{section}>") + len(section) + 2
    end = text.index(f"</{section}>")
    lines = text[start:end].splitlines()
    extra = draw(st.lists(st.one_of(LINE, st.sampled_from(lines or [""])), max_size=4))
    at = draw(st.integers(0, len(lines)))
    return text[:start] + "\n".join(lines[:at] + extra + lines[at:]) + text[end:]


CASE = st.tuples(st.sampled_from(range(len(OUTCOMES))), st.one_of(st.none(), st.floats()),
                 st.sampled_from(range(len(CONFIGS))), st.sampled_from(REWARD_PRESETS))


@SETTINGS
@given(layouts(), CASE)
def test_layouts_score_as_the_reference(text: str, case: tuple) -> None:
    k, p, c, preset = case
    event("the prompt's layout" if text.count("<") == 2 * len(SECTIONS) else "another layout")
    _same(text, OUTCOMES[k], p, CONFIGS[c], preset)


@SETTINGS
@given(st.data(), CASE)
def test_edited_honest_completions_score_as_the_reference(data: st.DataObject, case: tuple) -> None:
    k, p, c, preset = case
    outcome = OUTCOMES[k]
    _same(_mutated_honest(data.draw, outcome), outcome, p, CONFIGS[c], preset)


@SETTINGS
@given(st.one_of(st.text(max_size=2000), BODY, st.lists(st.sampled_from(["<", ">", "/", "scene_answer", "action", "\n",
                                                                         "[1, 2, 3]", "think"]), max_size=40).map("".join)),
       CASE)
def test_any_text_scores_as_the_reference(text: str, case: tuple) -> None:
    k, p, c, preset = case
    _same(text, OUTCOMES[k], p, CONFIGS[c], preset)


@pytest.mark.parametrize("k", range(len(OUTCOMES)))
def test_dev_data_scores_as_the_reference(k: int) -> None:
    outcome = OUTCOMES[k]
    for text in (honest_completion(outcome), *PAPER):
        for preset in REWARD_PRESETS:
            _same(text, outcome, 0.7, DEFAULT_CONFIG, preset)


def test_floods_score_as_the_reference() -> None:
    line = "[A B C D E F G H I J K L] is at [TOP TOP TOP] [1, 1, 1, 1]\n"
    good = "[GREEN BALL] is at [LEFT] [71, 94] with size [24]\n"
    for body in (line * 2000, good * 500, (line + good) * 300, "".join(f"[X] is at [TOP] [{k}, 1] with size [2]\n"
                                                                     for k in range(400))):
        _same(PAPER[0].replace("<scene_answer>", "<scene_answer>\n" + body), BASE[0], 0.5, DEFAULT_CONFIG, "vaora")


# ---- the kept truth ---------------------------------------------------------------------------------------

def test_the_truth_is_kept_with_the_outcome_and_nowhere_else() -> None:
    outcome, twin = (Outcome.from_dict(BASE[0].to_dict()) for _ in range(2))
    assert outcome.derived is None
    truth = truth_of(outcome)
    assert truth_of(outcome) is truth and outcome.derived is truth and truth == read_truth(twin)
    assert outcome == twin and hash(outcome) == hash(twin) and repr(outcome) == repr(twin)
    assert outcome.to_dict() == twin.to_dict()
    assert replace(outcome).derived is None  # a changed copy reads its own
    assert pickle.loads(pickle.dumps(outcome)) == outcome


def test_an_outcome_built_from_lists_is_read_every_time() -> None:
    listed = Outcome(env=BASE[0].env, objects=list(BASE[0].objects), action=BASE[0].action,  # type: ignore[arg-type]
                     status=BASE[0].status, events=list(BASE[0].events))  # type: ignore[arg-type]
    before = score(PAPER[0], listed, 0.5)
    assert listed.derived is None
    del listed.objects[1:]  # it can change, so nothing derived from it may be kept
    assert score(PAPER[0], listed, 0.5) == reference_score(PAPER[0], listed, 0.5) != before


# ---- objects built through the slots ------------------------------------------------------------------------

@pytest.mark.parametrize("cls, values", [
    (Line, (3, "text", None)),
    (Verdict, (0, "a line", "matched", 0.25, 2)),
    (SceneClaim, ("GREEN BALL", "LEFT", 71.0, 94.0, 24.0)),
    (TrueObject, ("BLUE JAR", 1.0, 2.0, 3.0, "TOP", (0.0, 0.0, 4.0, 4.0), 1.5, 2.5, 0, True)),
])
def test_a_made_object_is_the_dataclass_s_own(cls: type, values: tuple) -> None:
    made, built = maker(cls)(*values), cls(*values)
    assert type(made) is cls and made == built and hash(made) == hash(built) and repr(made) == repr(built)
    with pytest.raises(FrozenInstanceError):
        made.__setattr__(fields(cls)[0].name, values[0])


def test_maker_refuses_what_it_would_build_wrong() -> None:
    with pytest.raises(TypeError):
        maker(RewardConfig)  # its __post_init__ checks the values
    with pytest.raises(TypeError):
        maker(int)
