"""Instantiate CRAFT's question templates over a simulation record, as CRAFT's generator does.

The rules (hucvl/craft 85c50b2, `question_generation/svqa/generate_questions.py`, read, not copied;
`docs/craft.md`): each template is tried once per video (`instances_per_template=1`); its program is
expanded depth-first, each `filter_size/color/shape` node over every value of its type in a random
order, and a partial program whose `unique` does not refer is dropped; the first complete program
that runs is the question. The text is one of the template's phrasings, with `*word*` and each filled
value replaced by a random synonym and whitespace collapsed. CRAFT's answer-count rejection never
rejects here (its counts start at zero for every video and one instance is kept per template), so it
is not modelled. Randomness comes only from the `np.random.Generator` passed in.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.craft.questions.engine import HANDLERS, INVALID, Invalid, answer_str
from sim.craft.questions.record import Record
from sim.craft.questions.reference import CATEGORIES, QuestionFiles

STATIC_WORD = re.compile(r"\*(.+?)\*")  # generate_questions.py addSynonmysForStaticWords
# metadata.json types per template parameter type
_ANSWER_TYPE = {bool: "Boolean", int: "Count"}


@dataclass(frozen=True, slots=True)
class _State:
    nodes: tuple[dict, ...]  # the instantiated program so far (CRAFT node dicts)
    outputs: tuple[Any, ...]  # each node's output (evaluated once, when the node is appended)
    vals: tuple[tuple[str, str], ...]  # filled parameters, in fill order
    input_map: tuple[int, ...]  # template node index -> instantiated node index
    next_node: int


def _append(state: _State, node: dict, record: Record, vals: tuple[tuple[str, str], ...]) -> _State | None:
    handler = HANDLERS[node["type"]]
    out = handler(record, [state.outputs[i] for i in node["inputs"]], node.get("value_inputs", ()))
    if isinstance(out, Invalid):
        return None
    return _State(state.nodes + (node,), state.outputs + (out,), vals,
                  state.input_map + (len(state.nodes),), state.next_node + 1)


def instantiate_program(
    template: Mapping[str, Any], record: Record, metadata: Mapping[str, Any], rng: np.random.Generator
) -> tuple[tuple[dict, ...], dict[str, str], Any] | None:
    """The first program (depth-first, random value order) that runs on `record`, or None.

    Returns (program nodes with `value_inputs`, the filled parameters, the answer).
    """
    types = {p["name"]: p["type"] for p in template["params"]}
    tnodes = template["nodes"]
    first = _append(_State((), (), (), (), 0), {"type": tnodes[0]["type"], "inputs": [], "value_inputs": []},
                    record, ())
    stack = [first] if first is not None else []
    while stack:
        state = stack.pop()
        if state.next_node == len(tnodes):
            return state.nodes, dict(state.vals), state.outputs[-1]
        t = tnodes[state.next_node]
        inputs = [state.input_map[i] for i in t["inputs"]]
        side = t.get("side_inputs") or []
        if not side:
            child = _append(state, {"type": t["type"], "inputs": inputs, "value_inputs": []}, record, state.vals)
            if child is not None:
                stack.append(child)
            continue
        name = side[0]
        values = list(metadata["types"][types[name]])
        for k in rng.permutation(len(values)):
            val = values[int(k)]
            node = {"type": t["type"], "inputs": inputs, "value_inputs": [val]}
            child = _append(state, node, record, state.vals + ((name, val),))
            if child is not None:
                stack.append(child)
    return None


def _choice(rng: np.random.Generator, options: Sequence[str]) -> str:
    return options[int(rng.integers(len(options)))]


def question_text(
    template: Mapping[str, Any], vals: Mapping[str, str], synonyms: Mapping[str, Sequence[str]],
    rng: np.random.Generator,
) -> str:
    """One phrasing of the template with its static words and filled values put in synonyms."""
    text = _choice(rng, template["text"])
    for word in sorted(set(STATIC_WORD.findall(text))):
        text = text.replace(f"*{word}*", _choice(rng, synonyms[word]))
    for name, val in vals.items():
        text = text.replace(name, _choice(rng, synonyms[val]) if val in synonyms else val)
    return " ".join(text.split())


def answer_type(answer: Any, metadata: Mapping[str, Any]) -> str:
    """CRAFT's answer type: Boolean, Count, or the metadata type (Shape, Color, Size) of a word."""
    if type(answer) in _ANSWER_TYPE:
        return _ANSWER_TYPE[type(answer)]
    for kind in ("Shape", "Color", "Size"):
        if answer in metadata["types"][kind]:
            return kind
    return "Count"


def generate_for_record(
    record: Record, files: QuestionFiles, rng: np.random.Generator,
    categories: Sequence[str] = CATEGORIES,
) -> list[dict]:
    """Every template of `categories` instantiated at most once on `record`, as question records.

    The records have the dev set's fields (`questions.jsonl`), without the filter flags.
    """
    out: list[dict] = []
    for category in categories:
        for index, template in enumerate(files.templates[category]):
            found = instantiate_program(template, record, files.metadata, rng)
            if found is None:
                continue
            program, vals, answer = found
            out.append({
                "video_index": record.video_index, "simulation_id": record.simulation_id,
                "question_index": len(out), "category": category,
                "template_id": f"{category}_{index}", "template_filename": f"{category}.json",
                "question_family_index": index,
                "question": question_text(template, vals, files.synonyms, rng),
                "answer": answer, "answer_str": answer_str(answer),
                "answer_type": answer_type(answer, files.metadata),
                "program": [dict(n) for n in program],
            })
    return out


__all__ = ["INVALID", "answer_type", "generate_for_record", "instantiate_program", "question_text"]
