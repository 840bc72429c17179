"""The line templates of the answer sections (paper Appendix "Prompts"), matched token by token."""

from __future__ import annotations

import re
from dataclasses import dataclass

from service.vaora.frozen import maker
from service.vaora.labels import normalize_label
from sim.claims import BLOCK, COLLISION, ROTATION, SUPPORT, TEMPLATE_VERBS
from sim.labels import WHOLE_SCENE

# One token: a number (optional sign, optional decimals), an ASCII word, or one other visible char.
# The alternatives start on disjoint characters and nothing follows a repeat, so matching is linear.
_TOKEN = re.compile(r"-?\d+(?:\.\d+)?|[A-Z]+|\S")
# Dropped anywhere: optional brackets and markdown emphasis.
_IGNORED = frozenset("[](){}*`\"")
# Dropped at the end of a line: trailing periods and the like.
_TRAILING = frozenset(".;:!")
# Leading bullets: "-", "*", "•", numbered "1." / "1)" / "(1)", lettered "a." / "a)" / "(a)".
_BULLET = re.compile(r"(?:[-*+\u2022\u00b7\u2013\u2014>#]+|\(?(?:\d{1,3}|[A-Z])[.)]|\((?:\d{1,3}|[A-Z])\))\s+")
# A unit written after a number carries no meaning: the prompt's numbers are image pixels.
_UNITS = frozenset({"PX", "PIXEL", "PIXELS"})
# A line longer than this is not one of the templates (the longest is about 130 characters).
MAX_LINE_CHARS = 512  # paper Appendix "Prompts", longest template ~130 chars

# The action object's names: `RED BALL` (PHYRE prompt) and `RED OBJECT` (Virtual-Tool prompt).
ACTION_NAMES = frozenset({"RED BALL", "RED OBJECT"})  # paper Appendix "Prompts"
# Spellings of the whole-scene reference of `<placement_answer>`.
SCENE_NAMES = frozenset({WHOLE_SCENE, "SCENE", "ENTIRE SCENE", "WHOLE IMAGE", "IMAGE"})
# Template verbs (paper Appendix "Prompts", <causal_actions_answer>) to their template family.
VERBS: dict[str, str] = {verb: family for family, verbs in TEMPLATE_VERBS.items() for verb in verbs}
VERBS["COLLIDE"] = COLLISION  # "COLLIDE WITH" without its preposition
COLLIDE, ROTATE = "COLLIDE", "ROTATE"
ACTION_SUBJECT, CHAIN_SUBJECT = "ACTION", "CHAIN"
DIRECTIONS = frozenset({"LEFT", "RIGHT", "UP", "DOWN"})
CLOCKWISE, COUNTER_CLOCKWISE = "CLOCKWISE", "COUNTER-CLOCKWISE"
_ROTATIONS_ONE = {"CLOCKWISE": CLOCKWISE, "COUNTERCLOCKWISE": COUNTER_CLOCKWISE,
                  "ANTICLOCKWISE": COUNTER_CLOCKWISE}
_CHAIN_STOPS = frozenset({"STOPPED", "DEFLECTED", "BLOCKED"})
_PUSH_VERBS = frozenset({"PUSH", "MOVE", "SEND", "DRIVE"})
_TURN_VERBS = frozenset({"ROTATE", "TILT", "SPIN", "TURN"})

# Fast paths: the prompt's exact line styles (upper-cased). Every repeat is a single character class
# followed by a character outside it (no nested repeats), so matching is linear. A line they miss goes
# to the token matcher, which accepts everything they accept with the same result (the tests check).
_N = r"[A-Z][A-Z ]*"  # a name; `_plain` rejects double and trailing spaces afterwards
_L = r"[A-Z][A-Z_ -]*"  # a label; `normalize_label` decides
_W = r"[A-Z][A-Z-]*"  # a direction or rotation word
_NUM = r"-?\d+(?:\.\d+)?"  # the optional group starts with a literal "." that \d cannot match
_SCENE_FAST = re.compile(rf"\[({_N})\] IS AT \[({_L})\] \[({_NUM}), ({_NUM})\] WITH SIZE \[({_NUM})\]\.?")
_RED_FAST = re.compile(
    rf"THE \[({_N})\] SHOULD \[([A-Z]+(?: WITH)?)\] THE \[({_N})\] AT (?:THE CONTACT POINT |POINT )?"
    rf"\[({_NUM}), ({_NUM})\](?: TO PUSH IT TOWARDS \[({_W})\]| TO ROTATE IT \[({_W})\])?\.?"
)
_CHAIN_FAST = re.compile(
    rf"THE CHAIN ACTIONS CAUSE THE \[({_N})\] TO (?:MOVE \[({_W})\]|BE \[({_W})\]) "
    rf"AT POINT \[({_NUM}), ({_NUM})\]\.?"
)
_PLACEMENT_FAST = re.compile(rf"\[({_N})\] IS LOCATED AT THE \[({_L})\] OF THE \[({_N})\]\.?")
_ROTATION_WORDS = {"CLOCKWISE": "CLOCKWISE", "COUNTERCLOCKWISE": "COUNTER-CLOCKWISE",
                   "COUNTER-CLOCKWISE": "COUNTER-CLOCKWISE", "ANTICLOCKWISE": "COUNTER-CLOCKWISE",
                   "ANTI-CLOCKWISE": "COUNTER-CLOCKWISE"}


@dataclass(frozen=True, slots=True)
class SceneClaim:
    """`[NAME] is at [LABEL] [x, y] with size [d]`: an object, its scene label, centre and size."""

    name: str
    label: str
    x: float
    y: float
    size: float


@dataclass(frozen=True, slots=True)
class CollisionClaim:
    """A `<causal_actions_answer>` line.

    Attributes:
        subject: ACTION (the red-object templates) or CHAIN (the chain templates).
        target: the object hit or moved.
        kind: ROTATE (Rotation templates, chain turn) or COLLIDE (every other).
        direction: LEFT/RIGHT/UP/DOWN for COLLIDE, None when the template has none.
        rotation: CLOCKWISE/COUNTER-CLOCKWISE for ROTATE, else None.
        x: contact point, image pixels.
        y: contact point, image pixels.
        verb: the template verb as written (upper case), `MOVE`/`BE STOPPED`... for chains.
    """

    subject: str
    target: str
    kind: str
    direction: str | None
    rotation: str | None
    x: float
    y: float
    verb: str


@dataclass(frozen=True, slots=True)
class PlacementClaim:
    """`[RED BALL] is located at the [LABEL] of the [REF]`; REF is an object name or WHOLE SCENE."""

    label: str
    reference: str


# The fast paths build their claims through the slots (`service.vaora.frozen`).
_scene, _collision, _placement = maker(SceneClaim), maker(CollisionClaim), maker(PlacementClaim)


def tokens(line: str) -> list[str] | None:
    """Upper-case tokens of a line without bullets, brackets and trailing periods; None if too long."""
    if len(line) > MAX_LINE_CHARS:
        return None
    text = line.strip().upper()
    bullet = _BULLET.match(text)
    if bullet:
        text = text[bullet.end():]
    if "PX" in text or "PIXEL" in text:  # a unit may follow a number
        out: list[str] = []
        for t in _TOKEN.findall(text):
            if t in _IGNORED or (t in _UNITS and out and _is_number(out[-1])):
                continue
            out.append(t)
    else:
        out = [t for t in _TOKEN.findall(text) if t not in _IGNORED]
    while out and out[-1] in _TRAILING:
        out.pop()
    return out


def _plain(name: str) -> bool:
    """A fast-path name is words joined by single spaces (as the token matcher would join them)."""
    return "  " not in name and name[-1] != " "


def _is_number(token: str) -> bool:
    return token[0].isdigit() or (len(token) > 1 and token[0] == "-")


def _name(parts: list[str]) -> str | None:
    """An object name from its tokens: words and numbers joined by one space; `-`/`_` act as spaces."""
    words = [p for p in parts if p not in ("-", "_")]
    if not words or not all(p.isalnum() for p in words) or _is_number(words[0]):
        return None
    return " ".join(words)


def _find(toks: list[str], word: str, start: int) -> int:
    try:
        return toks.index(word, start)
    except ValueError:
        return -1


def _point(toks: list[str], i: int) -> tuple[float, float, int] | None:
    """`x , y` (comma optional) at toks[i:]; returns x, y and the index after them."""
    if i >= len(toks) or not _is_number(toks[i]):
        return None
    j = i + 1
    if j < len(toks) and toks[j] == ",":
        j += 1
    if j >= len(toks) or not _is_number(toks[j]):
        return None
    return float(toks[i]), float(toks[j]), j + 1


def _skip(toks: list[str], i: int, *optional: str) -> int:
    """Skip the optional words, in order, where present."""
    for word in optional:
        if i < len(toks) and toks[i] == word:
            i += 1
    return i


def _rotation(toks: list[str], i: int) -> tuple[str, int] | None:
    """CLOCKWISE / COUNTER-CLOCKWISE / COUNTERCLOCKWISE / COUNTER CLOCKWISE / ANTI-CLOCKWISE at toks[i:]."""
    if i < len(toks) and toks[i] in _ROTATIONS_ONE:
        return _ROTATIONS_ONE[toks[i]], i + 1
    if i < len(toks) and toks[i] in ("COUNTER", "ANTI"):
        j = _skip(toks, i + 1, "-")
        if j < len(toks) and toks[j] == "CLOCKWISE":
            return COUNTER_CLOCKWISE, j + 1
    return None


def scene_claim(line: str) -> SceneClaim | None:
    """`[NAME] is at [LABEL] [x, y] with size [d]` (also `is located at the`, `with a size of`)."""
    if len(line) > MAX_LINE_CHARS:
        return None
    upper = line.upper()
    m = _SCENE_FAST.fullmatch(upper)
    if m is not None:
        name, label, x, y, size = m.groups()
        label = normalize_label(label)
        if label is not None and _plain(name) and " IS " not in f" {name} ":
            return _scene(name, label, float(x), float(y), float(size))
    # Every spelling ends in `size [d]`: without the word the token matcher cannot match (a cheap
    # exit for a flood of malformed lines, the slow path's worst case).
    return _scene_tokens(line) if "SIZE" in upper else None


def _scene_tokens(line: str) -> SceneClaim | None:
    toks = tokens(line)
    if not toks:
        return None
    at_is = _find(toks, "IS", 0)
    name = _name(toks[:at_is]) if at_is > 0 else None
    if name is None:
        return None
    i = _skip(toks, at_is + 1, "LOCATED")
    if i >= len(toks) or toks[i] != "AT":
        return None
    i = _skip(toks, i + 1, "THE")
    j = i
    while j < len(toks) and not _is_number(toks[j]):
        j += 1
    label = normalize_label(" ".join(toks[i:j]))
    point = _point(toks, j) if label is not None else None
    if point is None:
        return None
    x, y, k = point
    k = _skip(toks, k, ",", "AND", "WITH", "A", "SIZE", "OF")
    if k != len(toks) - 1 or not _is_number(toks[k]) or "SIZE" not in toks[point[2]:k]:
        return None
    return SceneClaim(name, label, x, y, float(toks[k]))


def collision_claim(line: str) -> CollisionClaim | None:
    """One of the red-object templates (Block, Collision, Rotation, Support) or a chain template."""
    upper = line.upper() if len(line) <= MAX_LINE_CHARS else ""
    m = _RED_FAST.fullmatch(upper)
    if m is not None:
        claim = _red_fast(m)
        if claim is not None:
            return claim
    m = _CHAIN_FAST.fullmatch(upper)
    if m is not None:
        claim = _chain_fast(m)
        if claim is not None:
            return claim
    return _collision_tokens(line)


def _red_fast(m: re.Match[str]) -> CollisionClaim | None:
    subject, verb, target, x, y, direction, rotation = m.groups()
    template = VERBS.get(verb)
    if subject not in ACTION_NAMES or template is None or not _plain(target) or " AT " in f" {target} ":
        return None
    if direction is not None:
        if template != COLLISION or direction not in DIRECTIONS:
            return None
        return _collision(ACTION_SUBJECT, target, COLLIDE, direction, None, float(x), float(y), verb)
    if rotation is not None:
        turn = _ROTATION_WORDS.get(rotation)
        if template != ROTATION or turn is None:
            return None
        return _collision(ACTION_SUBJECT, target, ROTATE, None, turn, float(x), float(y), verb)
    if template not in (BLOCK, SUPPORT):
        return None
    return _collision(ACTION_SUBJECT, target, COLLIDE, None, None, float(x), float(y), verb)


def _chain_fast(m: re.Match[str]) -> CollisionClaim | None:
    target, moved, stopped, x, y = m.groups()
    if not _plain(target) or " TO " in f" {target} ":
        return None
    if stopped is not None:
        if stopped not in _CHAIN_STOPS:
            return None
        return _collision(CHAIN_SUBJECT, target, COLLIDE, None, None, float(x), float(y), f"BE {stopped}")
    turn = _ROTATION_WORDS.get(moved)
    if turn is not None:
        return _collision(CHAIN_SUBJECT, target, ROTATE, None, turn, float(x), float(y), "MOVE")
    if moved in DIRECTIONS:
        return _collision(CHAIN_SUBJECT, target, COLLIDE, moved, None, float(x), float(y), "MOVE")
    return None


def _collision_tokens(line: str) -> CollisionClaim | None:
    toks = tokens(line)
    if not toks:
        return None
    if "CHAIN" in toks[:2]:
        return _chain(toks)
    i = _skip(toks, 0, "THE")
    should = _find(toks, "SHOULD", i)
    if should < 0 or _name(toks[i:should]) not in ACTION_NAMES:
        return None
    i = should + 1
    if toks[i:i + 2] == ["COLLIDE", "WITH"]:
        verb, i = "COLLIDE WITH", i + 2
    elif i < len(toks) and toks[i] in VERBS:
        verb, i = toks[i], i + 1
    else:
        return None
    i = _skip(toks, i, "THE")
    at = _find(toks, "AT", i)
    target = _name(toks[i:at]) if at > i else None
    if target is None:
        return None
    point = _point(toks, _skip(toks, at + 1, "THE", "CONTACT", "POINT"))
    if point is None:
        return None
    x, y, k = point
    template = VERBS[verb]
    if k == len(toks):
        if template not in (BLOCK, SUPPORT):
            return None
        return CollisionClaim(ACTION_SUBJECT, target, COLLIDE, None, None, x, y, verb)
    if toks[k] != "TO" or k + 2 >= len(toks) or toks[k + 2] != "IT":
        return None
    if template == COLLISION and toks[k + 1] in _PUSH_VERBS:
        d = _skip(toks, k + 3, "TOWARDS", "TOWARD", "TO", "THE")
        if d == len(toks) - 1 and toks[d] in DIRECTIONS:
            return CollisionClaim(ACTION_SUBJECT, target, COLLIDE, toks[d], None, x, y, verb)
    elif template == ROTATION and toks[k + 1] in _TURN_VERBS:
        rotation = _rotation(toks, k + 3)
        if rotation is not None and rotation[1] == len(toks):
            return CollisionClaim(ACTION_SUBJECT, target, ROTATE, None, rotation[0], x, y, verb)
    return None


def _chain(toks: list[str]) -> CollisionClaim | None:
    """`The chain actions cause the [GREEN X] to move [DIR|ROT] / to be [STOPPED...] at point [x, y]`."""
    i = _skip(toks, 0, "THE")
    if toks[i:i + 1] != ["CHAIN"] or toks[i + 1:i + 2] not in (["ACTION"], ["ACTIONS"], ["REACTION"]):
        return None
    i = _skip(toks, i + 2, "WILL")
    if i >= len(toks) or toks[i] not in ("CAUSE", "CAUSES"):
        return None
    i = _skip(toks, i + 1, "THE")
    to = _find(toks, "TO", i)
    target = _name(toks[i:to]) if to > i else None
    if target is None or to + 1 >= len(toks):
        return None
    i = to + 1
    kind, direction, rotation, verb = COLLIDE, None, None, toks[i]
    if toks[i] == "BE" and i + 1 < len(toks) and toks[i + 1] in _CHAIN_STOPS:
        verb, i = f"BE {toks[i + 1]}", i + 2
    elif toks[i] == "MOVE" or toks[i] in _TURN_VERBS:
        i = _skip(toks, i + 1, "TOWARDS", "TOWARD", "TO", "THE")
        turn = _rotation(toks, i)
        if turn is not None:
            kind, rotation, i = ROTATE, turn[0], turn[1]
        elif verb == "MOVE" and i < len(toks) and toks[i] in DIRECTIONS:
            direction, i = toks[i], i + 1
        else:
            return None
    else:
        return None
    if i >= len(toks) or toks[i] != "AT":
        return None
    point = _point(toks, _skip(toks, i + 1, "THE", "CONTACT", "POINT"))
    if point is None or point[2] != len(toks):
        return None
    return CollisionClaim(CHAIN_SUBJECT, target, kind, direction, rotation, point[0], point[1], verb)


def placement_claim(line: str) -> PlacementClaim | None:
    """`[RED BALL] is located at the [LABEL] of the [REF]` (`RED OBJECT`; `is at`, `placed`, ...)."""
    m = _PLACEMENT_FAST.fullmatch(line.upper()) if len(line) <= MAX_LINE_CHARS else None
    if m is not None:
        subject, label, reference = m.groups()
        label = normalize_label(label)
        if subject in ACTION_NAMES and label is not None and _plain(reference):
            return _placement(label, WHOLE_SCENE if reference in SCENE_NAMES else reference)
    return _placement_tokens(line)


def _placement_tokens(line: str) -> PlacementClaim | None:
    toks = tokens(line)
    if not toks:
        return None
    i = _skip(toks, 0, "THE")
    at_is = _find(toks, "IS", i)
    if at_is < 0 or _name(toks[i:at_is]) not in ACTION_NAMES:
        return None
    i = _skip(toks, at_is + 1, "LOCATED")
    i = _skip(toks, i, "PLACED")
    i = _skip(toks, i, "POSITIONED")
    if i >= len(toks) or toks[i] not in ("AT", "ON", "IN", "TO"):
        return None
    i = _skip(toks, i + 1, "THE")
    of = _find(toks, "OF", i)
    label = normalize_label(" ".join(toks[i:of])) if of > i else None
    reference = _name(toks[_skip(toks, of + 1, "THE"):]) if label is not None else None
    if reference is None:
        return None
    return PlacementClaim(label, WHOLE_SCENE if reference in SCENE_NAMES else reference)


def numbers_only(body: str) -> list[float] | None:
    """The numbers of a body that holds only numbers, commas, brackets and spaces (an `<action>`)."""
    toks = tokens(" ".join(body.split()))
    if toks is None:
        return None
    values: list[float] = []
    for t in toks:
        if _is_number(t):
            values.append(float(t))
        elif t != ",":
            return None
    return values
