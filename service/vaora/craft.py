"""CRAFT VQA rewards: the final answer against the truth, r_G of the scene lines, the causal lines.

Pure functions of (completion, CraftTruth, preset). The answer rule, the causal-line rule and the
presets are in `docs/craft.md` ("Scoring"); r_G is PHYRE's (`service.vaora.score`), called unchanged
on the initial scene's objects after both sides' names are put in one vocabulary.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from service.vaora.config import DEFAULT_CONFIG
from service.vaora.parse import parse
from service.vaora.score import score_reasoning
from sim.outcome import Outcome

CRAFT_REWARD_VERSION = "craft-reward/1.0"  # bump when a rule, weight or limit below changes
MAX_ANSWER_CHARS = 64  # a direct answer is one word or number; longer is not one (prompt: "ONLY")
MAX_CAUSAL_LINES = 2  # paper Appendix "CraftVQA" prompt: "Output 1-2 lines"
CAUSAL_WEIGHT = 0.5  # each true causal line; two make 1
CAUSAL_PENALTY = 0.25  # each false, unreadable, repeated or extra causal line
DEFAULT_CRAFT_PRESET = "answer-rg"

# Number words a model may write for a count (CRAFT's counts are 0..10: generate_questions.py reset_counts).
NUMBER_WORDS = {w: str(i) for i, w in enumerate(
    "zero one two three four five six seven eight nine ten".split())}
BOOLEAN_WORDS = {"true": "true", "yes": "true", "false": "false", "no": "false"}
# The prompt's object words and CRAFT's synonyms (svqa/synonyms.json: cube/block, sphere/ball) put
# into one vocabulary, used for answers and for object names alike.
SHAPE_WORDS = {
    "cube": "cube", "block": "cube", "box": "cube", "square": "cube",
    "circle": "circle", "ball": "circle", "sphere": "circle", "disc": "circle", "disk": "circle",
    "triangle": "triangle",
    "basket": "basket", "container": "basket", "bucket": "basket", "jar": "basket",
    "ground": "ground", "floor": "ground",
    "platform": "platform", "bar": "platform", "plank": "platform",
    "ramp": "ramp", "wall": "wall", "grey": "gray",
}
_ANSWER_TAG = re.compile(r"<\s{0,8}final_answer\s{0,8}>(.*?)<\s{0,8}/\s{0,8}final_answer\s{0,8}>", re.S | re.I)
_STRIP = " \t\r\n\"'`*.!,;:()[]{}"
_LEAD = re.compile(r"^(?:the answer is|answer:|a|an|the)\s+", re.I)
_MOTION = re.compile(r"^\s*(?:[-*]\s*)?the chain actions cause the\s+\[[^\]]{1,40}\]\s+to move\b", re.I)
_ENTER = re.compile(r"\benter(?:s)?\s+(?:the\s+)?\[([^\]]{1,40})\]", re.I)
_CAUSAL = re.compile(r"^\s*(?:[-*]\s*)?the\s+\[([^\]]{1,40})\]\s+will\s+(.{1,60}?)\s+(?:the\s+)?\[([^\]]{1,40})\]", re.I)


@dataclass(frozen=True, slots=True)
class CraftTruth:
    """What a CRAFT question is scored against.

    Attributes:
        answer: CRAFT's `answer_str` (`True`, `2`, `red`, ...).
        objects: the initial scene as an Outcome (objects in image pixels, names like `RED CUBE`).
        contacts: pairs of object names that touch in the simulated run (any contact event).
        entered: names of the objects that enter the basket in the simulated run.
    """

    answer: str
    objects: Outcome
    contacts: frozenset[frozenset[str]] = frozenset()
    entered: frozenset[str] = frozenset()


@dataclass(frozen=True, slots=True)
class CraftPreset:
    """Which parts make the total: always the answer; r_G and the causal lines where on."""

    name: str
    grounding: bool
    causal: bool


CRAFT_PRESETS = {p.name: p for p in (
    CraftPreset("answer", grounding=False, causal=False),  # accuracy, as the paper's table reports
    CraftPreset("answer-rg", grounding=True, causal=False),  # answer + r_G
    CraftPreset("answer-rg-causal", grounding=True, causal=True),  # answer + r_G + r_causal
)}


@dataclass(frozen=True, slots=True)
class CraftBreakdown:
    """A CRAFT reward: `score` = answer_correct + r_G (if on) + r_causal (if on), in [0, 3]."""

    score: float
    answer_correct: float
    grounding: float
    causal: float
    answer: str | None
    format_ok: bool
    reward: str
    causal_verdicts: tuple[str, ...]
    reward_version: str = CRAFT_REWARD_VERSION

    def to_dict(self) -> dict[str, Any]:
        """The JSON form `/reward` returns for `env: "craft"`."""
        return dataclasses.asdict(self) | {"causal_verdicts": list(self.causal_verdicts)}


def final_answer(completion: str) -> str | None:
    """The body of the last `<final_answer>` block, or None (the text is capped before any regex)."""
    text = completion[-DEFAULT_CONFIG.max_completion_chars:] if isinstance(completion, str) else ""
    found = _ANSWER_TAG.findall(text)
    return found[-1] if found else None


def normalize_answer(text: str | None) -> str | None:
    """One answer in CRAFT's words, lower case: `true`/`false`, digits, a colour or shape word; else None.

    Case, surrounding quotes and punctuation, a leading article, "yes"/"no" and the number words
    zero..ten are normalised; synonyms map as CRAFT's (`block` is `cube`, `ball` is `circle`, `grey` is
    `gray`), a plural `s` is dropped. Anything else (several words, a list of candidates) is None.
    """
    if text is None:
        return None
    t = " ".join(text.split()).strip(_STRIP)
    if not t or len(t) > MAX_ANSWER_CHARS:
        return None
    t = _LEAD.sub("", t.lower()).strip(_STRIP)
    if not t or " " in t or "," in t or "/" in t:
        return None
    for word in (t, t[:-1] if t.endswith("s") else t):
        for table in (BOOLEAN_WORDS, NUMBER_WORDS, SHAPE_WORDS):
            if word in table:
                return table[word]
    return t if t.isdigit() else (t if t.isalpha() else None)


def answer_correct(completion: str, truth_answer: str) -> float:
    """1.0 when the last `<final_answer>` equals the true answer after `normalize_answer`, else 0.0."""
    got = normalize_answer(final_answer(completion))
    return 1.0 if got is not None and got == normalize_answer(str(truth_answer)) else 0.0


def canonical_name(name: str) -> str:
    """An object name in one vocabulary: upper case, each colour/shape word mapped (`BLOCK` is `CUBE`)."""
    words = re.sub(r"[-_]", " ", name).lower().split()
    return " ".join(SHAPE_WORDS.get(w, w) for w in words).upper()


def _canonical_outcome(outcome: Outcome) -> Outcome:
    objects = tuple(dataclasses.replace(o, name=canonical_name(o.name)) for o in outcome.objects)
    return dataclasses.replace(outcome, objects=objects, events=())


def grounding(completion: str, objects: Outcome) -> float:
    """r_G (PHYRE's rule, paper eq. 3) of the `<scene_answer>` lines against the initial scene's objects."""
    reasoning = parse(completion)
    scene = tuple(
        dataclasses.replace(line, claim=dataclasses.replace(line.claim, name=canonical_name(line.claim.name)))
        if line.claim is not None else line
        for line in reasoning.scene
    )
    reasoning = dataclasses.replace(reasoning, scene=scene, collisions=(), placements=())
    return score_reasoning(reasoning, _canonical_outcome(objects), None, preset="vaora-rg").r_grounding


def _causal_lines(completion: str) -> list[str]:
    text = completion[-DEFAULT_CONFIG.max_completion_chars:] if isinstance(completion, str) else ""
    m = list(re.finditer(r"<causal_actions_answer>(.*?)</causal_actions_answer>", text, re.S | re.I))
    if not m:
        return []
    return [ln.strip() for ln in m[-1].group(1).splitlines() if ln.strip()]


def causal(completion: str, truth: CraftTruth) -> tuple[float, tuple[str, ...]]:
    """r_causal: the causal lines that state a checkable event, against the simulated run; in [0, 1].

    An Interaction line `The [A] will <verb> the [B] ...` is true when A and B touch in the run; a
    Final State line `... enter the [BASKET]` is true when A enters the basket. Lines about an end
    location or a motion are not checked (0, no penalty). r = clamp(0.5 * true - 0.25 * bad, 0, 1),
    where bad = false, unreadable (`The [..] will ...` not found), repeated, or past the second line.
    """
    verdicts: list[str] = []
    seen: set[str] = set()
    good = bad = 0
    for k, line in enumerate(_causal_lines(completion)):
        key = " ".join(line.upper().split())
        m = _CAUSAL.match(line)
        if k >= MAX_CAUSAL_LINES or key in seen:
            verdict = "over_limit" if k >= MAX_CAUSAL_LINES else "duplicate"
        elif m is None:
            verdict = "unchecked" if _MOTION.match(line) else "unparsed"
        else:
            a, verb, b = canonical_name(m.group(1)), m.group(2).lower(), canonical_name(m.group(3))
            enter = _ENTER.search(line)
            if enter is not None:
                into = canonical_name(enter.group(1)).split()
                verdict = ("true" if a in truth.entered else "false") if "BASKET" in into else "unchecked"
            elif verb.startswith(("end", "move")) or "move" in verb:
                verdict = "unchecked"
            else:
                verdict = "true" if frozenset((a, b)) in truth.contacts else "false"
        seen.add(key)
        verdicts.append(verdict)
        good += verdict == "true"
        bad += verdict in ("false", "unparsed", "duplicate", "over_limit")
    r = CAUSAL_WEIGHT * good - CAUSAL_PENALTY * bad
    return (0.0 if r <= 0 else min(1.0, r)), tuple(verdicts)


def score_craft(completion: str, truth: CraftTruth, preset: str = DEFAULT_CRAFT_PRESET) -> CraftBreakdown:
    """The CRAFT reward of one completion (never raises on the text).

    Raises:
        ValueError: an unknown preset (the message lists the known ones).
    """
    if preset not in CRAFT_PRESETS:
        raise ValueError(f"reward: unknown CRAFT preset {preset!r}; known: {', '.join(CRAFT_PRESETS)}")
    p = CRAFT_PRESETS[preset]
    text = completion if isinstance(completion, str) else ""
    raw = final_answer(text)
    correct = answer_correct(text, truth.answer)
    r_g = grounding(text, truth.objects) if p.grounding else 0.0
    r_c, verdicts = causal(text, truth) if p.causal else (0.0, ())
    return CraftBreakdown(
        score=correct + r_g + r_c, answer_correct=correct, grounding=r_g, causal=r_c,
        answer=None if raw is None else raw.strip()[:MAX_ANSWER_CHARS], format_ok=raw is not None,
        reward=p.name, causal_verdicts=verdicts,
    )


def truth_from_record(
    answer: str, objects: Outcome, names: Mapping[int, str], events: Sequence[tuple[str, Sequence[int]]],
) -> CraftTruth:
    """A CraftTruth from a question's answer, the initial scene, object names by uniqueID and the events.

    `events` are (type, object uniqueIDs) of the simulated run (`sim.craft.questions.Record.events`).
    """
    contacts, entered = set(), set()
    for kind, objs in events:
        if len(objs) != 2 or objs[0] not in names or objs[1] not in names:
            continue
        a, b = canonical_name(names[objs[0]]), canonical_name(names[objs[1]])
        if kind in ("Collision", "StartTouching"):
            contacts.add(frozenset((a, b)))
        elif kind == "ContainerEndUp":
            entered.add(b)
    return CraftTruth(str(answer), objects, frozenset(contacts), frozenset(entered))
