"""Rules of the reward that a mutation of the code would break silently, each pinned by a hand-worked case.

Each expected value is derived here from the rule's statement (the paper's formulas, docs/reward.md), not
read from the scorer: the cases were chosen where a changed operator, constant or branch of the rule
gives a different number (`make mutation`, benchmarks/mutation.md).
"""

from __future__ import annotations


import pytest

from service.vaora import SECTIONS, parse, parse_action
from service.vaora.executed import CENTRE_TOLERANCE, RADIUS_TOLERANCE, executed_outcome, same_action
from service.vaora.grounding import grounding_score
from service.vaora.truth import TrueObject, index_objects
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
