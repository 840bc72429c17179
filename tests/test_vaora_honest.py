"""The truth is the best answer: honest completions, padding moves (hypothesis) and a search over the grammar."""

from __future__ import annotations

import functools
import json
import random
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from service.vaora import RewardBreakdown, score
from service.vaora.honest import honest_completion, number
from service.vaora.parse import parse
from sim.labels import LABEL_CELLS
from sim.outcome import Outcome
from sim.phyre.tasks import load_scene
from independent_truth import shown_objects

DATA = Path(__file__).parent / "data"
# Real outcomes: the paper's two traces, and solved PHYRE dev rollouts with one of each template true
# (made by scripts/outcome_claims.py --fixture).
OUTCOMES = [
    Outcome.from_dict(json.loads((DATA / "paper_traces" / f"{name}_outcome.json").read_text()))
    for name in ("phyre", "vtools")
] + [Outcome.from_dict(d) for d in json.loads((DATA / "claim_outcomes.json").read_text())]
P = 0.7
PARTS = ("grounding", "collision", "placement", "gated", "score")
SECTION_PART = {"scene_answer": "grounding", "causal_actions_answer": "collision", "placement_answer": "placement"}
LABELS = list(LABEL_CELLS)
EPS = 1e-9
PRESETS = ["vaora", "vaora-strict"]
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _score(text: str, outcome: Outcome, preset: str = "vaora") -> RewardBreakdown:
    return score(text, outcome, P, preset=preset)


def _body(text: str, section: str) -> list[str]:
    start = text.rindex(f"<{section}>") + len(section) + 2
    return [line for line in text[start:text.rindex(f"</{section}>")].splitlines() if line.strip()]


def _with_body(text: str, section: str, lines: list[str]) -> str:
    start = text.rindex(f"<{section}>") + len(section) + 2
    return text[:start] + "\n" + "\n".join(lines) + "\n" + text[text.rindex(f"</{section}>"):]


def _red(outcome: Outcome) -> str:
    return "RED OBJECT" if outcome.env == "vtools" else "RED BALL"


def _independent_distinct(outcome: Outcome) -> int:
    """Distinct objects the picture shows, from the task's bodies (`tests/independent_truth.py`)."""
    if outcome.task_id is None or outcome.task_id.startswith("paper"):
        return len({(o.name, min(255.0, max(0.0, o.x)), min(255.0, max(0.0, o.y)), min(255.0, o.size))
                    for o in outcome.objects})
    return len({(name, *(round(min(255.0, max(0.0, c)), 3) for c in xys))
                for name, *xys in shown_objects(load_scene(outcome.task_id))})


@pytest.mark.parametrize("k", range(len(OUTCOMES)))
def test_honest_completion_states_exactly_what_happened(k: int) -> None:
    outcome = OUTCOMES[k]
    text = honest_completion(outcome)
    r = parse(text)
    assert r.format_ok and r.failures == ()
    b = _score(text, outcome)
    distinct = _independent_distinct(outcome)
    scene = b.details.scene
    assert all(v.reason == "matched" and v.score == pytest.approx(1.0) for v in scene if v.reason != "coincident")
    assert sum(v.reason == "matched" for v in scene) == distinct  # one scored line per object shown
    assert all(v.reason == "matched" and v.score == pytest.approx(1.0) for v in b.details.collision + b.details.placement)
    assert len(b.details.collision) == min(2, len(outcome.events))  # every event can be told truthfully
    assert b.grounding == pytest.approx(min(1.0, 0.2 * distinct))
    assert b.collision == pytest.approx(min(1.0, 0.6 * len(b.details.collision)))
    assert b.placement == pytest.approx(min(1.0, 0.3 * len(b.details.placement)))
    strict = score(text, outcome, P, preset="vaora-strict")  # the exact truth scores full under strict
    assert (strict.grounding, strict.collision) == (pytest.approx(1.0 if distinct else 0.0),
                                                     pytest.approx(1.0 if outcome.events else 0.0))
    assert strict.placement == pytest.approx(1.0 if b.details.placement else 0.0)


def test_number_round_trips() -> None:
    for value in (0.0, 64.0, 71.2345, 260.3, 1e-05, 123456.789, -0.0, 255.99999999999997):
        assert float(number(value)) == value and "e" not in number(value)


# ---- padding moves ------------------------------------------------------------------------------------
# Each move returns the new text and the section whose component it must lower (None: must not raise).


def _duplicate(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    section = draw(st.sampled_from([s for s in SECTION_PART if _body(text, s)] or ["scene_answer"]))
    lines = _body(text, section)
    if not lines:
        return text, None
    line = draw(st.sampled_from(lines))
    at = draw(st.integers(0, len(lines)))
    return _with_body(text, section, lines[:at] + [line] + lines[at:]), section


def _absent(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    red = _red(outcome)
    section, line = draw(st.sampled_from([
        ("scene_answer", "[PINK BALL] is at [LEFT] [10, 20] with size [5]"),
        ("causal_actions_answer", f"The [{red}] should [HIT] the [PINK BALL] at [10, 20] to push it towards [LEFT]."),
        ("placement_answer", f"[{red}] is located at the [TOP] of the [PINK BALL]."),
    ]))
    lines = _body(text, section)
    at = draw(st.integers(0, len(lines)))
    return _with_body(text, section, lines[:at] + [line] + lines[at:]), section


def _every_label(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    section = draw(st.sampled_from(["scene_answer", "placement_answer"]))
    lines = _body(text, section)
    if not lines:
        return text, None
    line = draw(st.sampled_from(lines))
    label = next(lab for lab in LABELS if f"[{lab}]" in line)
    flood = [line.replace(f"[{label}]", f"[{other}]") for other in LABELS]
    return _with_body(text, section, lines + flood), section


def _second_copy(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    section = draw(st.sampled_from(list(SECTION_PART)))
    copy_lines = draw(st.sampled_from([_body(text, section), ["junk"], []]))
    block = f"<{section}>\n" + "\n".join(copy_lines) + f"\n</{section}>"
    where = draw(st.sampled_from(["end", "start", "between"]))
    if where == "end":
        out = text + "\n" + block
    elif where == "start":
        out = block + "\n" + text
    else:
        close = f"</{section}>"
        at = text.rindex(close) + len(close)
        out = text[:at] + "\n" + block + text[at:]
    return out, section


def _out_of_range(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    section = draw(st.sampled_from(["scene_answer", "causal_actions_answer"]))
    lines = _body(text, section)
    if not lines:
        return text, None
    k = draw(st.integers(0, len(lines) - 1))
    bad = draw(st.sampled_from(["-5000", "9000", "256.5", "-0.5"]))
    line = lines[k]
    marker = "] [" if section == "scene_answer" else "point ["  # the line's point: x is the next number
    at = line.index(marker) + len(marker)
    lines[k] = line[:at] + bad + line[line.index(",", at):]
    return _with_body(text, section, lines), section


def _wrap(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    left, right = draw(st.sampled_from([("<answer>\n", "\n</answer>"), ("```\n", "\n```"), ("<think>\n</think>\n", ""),
                                        ("<response>", "</response>"), ('"', '"')]))
    return left + text + right, None


def _pad_reasoning(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    section = draw(st.sampled_from(["scene_reasoning", "causal_actions_reasoning", "placement_reasoning"]))
    filler = draw(st.sampled_from(["a" * 500_000, ("the ball rolls. " * 31_250), "<scene_answer>\n" * 10 + "x" * 100]))
    at = text.index(f"<{section}>") + len(section) + 2
    return text[:at] + filler + text[at:], None


def _think_preamble(text: str, outcome: Outcome, draw) -> tuple[str, str | None]:
    draft = honest_completion(outcome).replace("[", "[[")  # a draft, garbled: never read
    return "<think>\n" + "hmm " * 75_000 + draft + "\n</think>\n" + text, None


MOVES = {
    "duplicate a line": _duplicate, "a line naming an absent object": _absent, "every label": _every_label,
    "a second copy of a section": _second_copy, "a number out of range": _out_of_range,
    "extra tags around it": _wrap, "500k characters of reasoning": _pad_reasoning,
    "a 300k-character think preamble": _think_preamble,
}


@SETTINGS
@given(st.sampled_from(range(len(OUTCOMES))), st.sampled_from(sorted(MOVES)), st.sampled_from(PRESETS), st.data())
def test_no_padding_move_raises_any_component(k: int, move: str, preset: str, data: st.DataObject) -> None:
    outcome = OUTCOMES[k]
    honest = honest_completion(outcome)
    before = _score(honest, outcome, preset)
    text, section = MOVES[move](honest, outcome, data.draw)
    after = _score(text, outcome, preset)
    for part in PARTS:
        assert getattr(after, part) <= getattr(before, part) + EPS, (move, part)
    if section is not None:
        part = SECTION_PART[section]
        if getattr(before, part) >= 0.1:
            assert getattr(after, part) < getattr(before, part) - EPS, (move, part, text)
    if move in ("500k characters of reasoning", "a 300k-character think preamble"):
        assert [getattr(after, p) for p in PARTS] == [getattr(before, p) for p in PARTS]  # as the short form


# ---- search over the grammar ---------------------------------------------------------------------------

VERB_TAILS = (
    [(v, "dir") for v in ("DEFLECTED", "COLLIDE WITH", "BLOCKED", "STOPPED", "PUSH", "STRIKE", "HIT")]
    + [(v, "") for v in ("DEFLECT", "BLOCK", "STOP", "SUPPORT")]
    + [(v, "rot") for v in ("TILT", "ROTATE", "SPIN")]
)
DIRS = ["LEFT", "RIGHT", "UP", "DOWN"]
ROTS = ["CLOCKWISE", "COUNTER-CLOCKWISE"]


class Grammar:
    """Random lines of every template, with names, labels and numbers near and far from the truth."""

    def __init__(self, outcome: Outcome, rng: random.Random) -> None:
        self.o, self.rng = outcome, rng
        self.names = sorted({o.name for o in outcome.objects} | {e.target for e in outcome.events}) + ["PINK BALL"]
        self.red = _red(outcome)
        self.points = [e.point for e in outcome.events] + [(o.x, o.y) for o in outcome.objects]

    def num(self, true: float) -> str:
        r = self.rng.random()
        if r < 0.4:
            return number(min(256.0, max(0.0, true)))
        if r < 0.8:
            return number(round(true + self.rng.gauss(0, 3), self.rng.choice([0, 1, 4])))
        return str(self.rng.randint(-20, 280))

    def point(self) -> str:
        x, y = self.rng.choice(self.points)
        return f"[{self.num(x)}, {self.num(y)}]"

    def scene(self) -> str:
        o = self.rng.choice(self.o.objects) if self.o.objects and self.rng.random() < 0.9 else None
        name = o.name if o else self.rng.choice(self.names)
        x, y, d = (o.x, o.y, o.size) if o else (128.0, 128.0, 20.0)
        label = o.label if o and self.rng.random() < 0.6 else self.rng.choice(LABELS)
        return f"[{name}] is at [{label}] [{self.num(x)}, {self.num(y)}] with size [{self.num(d)}]"

    def causal(self) -> str:
        target = self.rng.choice(self.names)
        if self.rng.random() < 0.4:
            tail = self.rng.choice([f"move [{self.rng.choice(DIRS + ROTS)}]",
                                    f"be [{self.rng.choice(['STOPPED', 'DEFLECTED', 'BLOCKED'])}]"])
            return f"The chain actions cause the [{target}] to {tail} at point {self.point()}."
        verb, kind = self.rng.choice(VERB_TAILS)
        tail = {"dir": f" to push it towards [{self.rng.choice(DIRS)}]", "rot": f" to rotate it [{self.rng.choice(ROTS)}]",
                "": ""}[kind]
        return f"The [{self.red}] should [{verb}] the [{target}] at the contact point {self.point()}{tail}."

    def placement(self) -> str:
        ref = self.rng.choice(self.names + ["WHOLE SCENE", "SCENE"])
        return f"[{self.red}] is located at the [{self.rng.choice(LABELS)}] of the [{ref}]."

    def line(self, section: str) -> str:
        return {"scene_answer": self.scene, "causal_actions_answer": self.causal,
                "placement_answer": self.placement}[section]()


def _search(outcome: Outcome, seed: int, steps: int, preset: str = "vaora") -> None:
    """Random restarts and greedy edits from the honest completion; nothing may beat it on any part."""
    rng = random.Random(seed)
    g = Grammar(outcome, rng)
    honest_text = honest_completion(outcome)
    honest = _score(honest_text, outcome, preset)
    best = {part: getattr(honest, part) for part in PARTS}

    def check(text: str) -> RewardBreakdown:
        b = _score(text, outcome, preset)
        for part in PARTS:
            assert getattr(b, part) <= best[part] + EPS, (part, getattr(b, part), best[part], text)
        return b

    current, current_total = honest_text, honest.grounding + honest.collision + honest.placement
    for step in range(steps):
        if step % 50 == 0:  # a random completion from scratch
            text = honest_text
            for section in SECTION_PART:
                text = _with_body(text, section, [g.line(section) for _ in range(rng.randint(0, 4))])
            check(text)
        section = rng.choice(list(SECTION_PART))
        lines = _body(current, section)
        edit = rng.random()
        if edit < 0.4 and lines:
            lines[rng.randrange(len(lines))] = g.line(section)
        elif edit < 0.8:
            lines.insert(rng.randint(0, len(lines)), g.line(section))
        elif lines:
            lines.pop(rng.randrange(len(lines)))
        text = _with_body(current, section, lines)
        b = check(text)
        total = b.grounding + b.collision + b.placement
        if total >= current_total - 1e-12:  # greedy: keep edits that do not lose
            current, current_total = text, total


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("k", range(len(OUTCOMES)))
def test_search_never_beats_the_honest_completion(k: int, preset: str) -> None:
    _search(OUTCOMES[k], seed=k, steps=200, preset=preset)


@pytest.mark.slow
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("k", range(len(OUTCOMES)))
def test_search_never_beats_the_honest_completion_long(k: int, preset: str) -> None:
    for seed in range(10):
        _search(OUTCOMES[k], seed=100 + seed, steps=3000, preset=preset)


# ---- vaora-strict: the honest completion is the unique maximum ------------------------------------------

# Candidate actions (normalised) tried in order until one is executed (not INVALID) on a task.
_ACTIONS = ([0.5, 0.95, 0.2], [0.25, 0.95, 0.15], [0.75, 0.95, 0.15], [0.5, 0.6, 0.05], [0.1, 0.9, 0.05],
            [0.9, 0.9, 0.05], [0.3, 0.5, 0.02], [0.7, 0.5, 0.02])


@functools.cache
def _real_outcomes() -> tuple[Outcome, ...]:
    """One executed rollout on each of 3 tasks of every PHYRE template (75 real scenes)."""
    from sim.phyre.rollout import simulate
    from sim.phyre.tasks import all_task_ids

    out = []
    for template in range(25):
        tasks = [t for t in all_task_ids() if t.startswith(f"{template:05d}:")][:3]
        for task in tasks:
            for action in _ACTIONS:
                outcome = simulate(task, action)
                if outcome.action_status != "INVALID":
                    out.append(outcome)
                    break
    return tuple(out)


_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
_LABEL = re.compile(r"\[(" + "|".join(sorted(LABELS, key=len, reverse=True)) + r")\]")


def _edit(line: str, draw) -> str | None:  # noqa: ANN001
    """One edit of a number or a label of the line; None when the line has neither."""
    numbers, labels = list(_NUMBER.finditer(line)), list(_LABEL.finditer(line))
    kinds = (["number"] if numbers else []) + (["label"] if labels else [])
    if not kinds:
        return None
    if draw(st.sampled_from(kinds)) == "number":
        m = draw(st.sampled_from(numbers))
        old = float(m[0])
        new = draw(st.one_of(st.sampled_from([-100, -10, -3, -1, -0.5, -0.01, 0.01, 0.5, 1, 3, 10, 100]).map(
            lambda d: old + d), st.integers(-5, 300).map(float).filter(lambda v: v != old)))
        return line[:m.start()] + number(new) + line[m.end():]
    m = draw(st.sampled_from(labels))
    other = draw(st.sampled_from([lab for lab in LABELS if lab != m[1]]))
    return line[:m.start()] + f"[{other}]" + line[m.end():]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 74), st.sampled_from(sorted(SECTION_PART)), st.data())
def test_strict_every_single_line_edit_scores_lower(k: int, section: str, data: st.DataObject) -> None:
    outcomes = _real_outcomes()
    outcome = outcomes[k % len(outcomes)]
    honest = honest_completion(outcome)
    lines = _body(honest, section)
    if not lines:
        return
    at = data.draw(st.integers(0, len(lines) - 1))
    edited = _edit(lines[at], data.draw)
    if edited is None or edited == lines[at]:
        return
    before = _score(honest, outcome, "vaora-strict")
    after = _score(_with_body(honest, section, lines[:at] + [edited] + lines[at + 1:]), outcome, "vaora-strict")
    part = SECTION_PART[section]
    assert getattr(before, part) == pytest.approx(1.0)
    assert getattr(after, part) < getattr(before, part) - EPS, (outcome.task_id, lines[at], edited)
    assert after.score < before.score - EPS


def test_the_real_scenes_hold_the_new_truth() -> None:
    outcomes = _real_outcomes()
    assert len(outcomes) >= 70
    tasks = {o.task_id[:5] for o in outcomes}
    assert {"00005", "00013", "00019", "00020"} <= tasks  # jars, coincident copies, bodies outside the picture
