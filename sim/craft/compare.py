"""Agreement between two CRAFT simulation records (ours and CRAFT's own), never by event id.

Events are compared as (type, step, objects) in node order; CRAFT's ids are heap addresses.
enables/prevents entries are compared through the events their ids name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

EventKey = tuple[str, int, tuple[int, ...]]


def event_keys(output: Mapping[str, Any]) -> list[EventKey]:
    """The nodes of one simulation output as (type, step, objects), in their order."""
    return [(n["type"], n["step"], tuple(n["objects"])) for n in output["causal_graph"]["nodes"]]


def _end_scene(output: Mapping[str, Any]) -> list[dict[str, Any]]:
    return next(s["scene"]["objects"] for s in output["scene_states"] if s["step"] != 0)


@dataclass(frozen=True, slots=True)
class OutputAgreement:
    """How one of our outputs compares with the reference output of the same run.

    same_events: identical node lists (type, step, objects, order). same_event_set: the same
    multiset with objects unordered, whatever the order. same_end_state: every end-state field equal.
    first_difference: index of the first differing node (None when the lists agree).
    """

    same_events: bool
    same_event_set: bool
    same_end_state: bool
    first_difference: int | None
    ours: int
    theirs: int


def compare_outputs(ours: Mapping[str, Any], theirs: Mapping[str, Any]) -> OutputAgreement:
    """Compare two outputs of the same scene."""
    a, b = event_keys(ours), event_keys(theirs)
    first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    if first is None and len(a) != len(b):
        first = min(len(a), len(b))

    def unordered(keys: list[EventKey]) -> list[tuple[str, int, tuple[int, ...]]]:
        return sorted((t, s, tuple(sorted(o))) for t, s, o in keys)

    return OutputAgreement(
        same_events=a == b, same_event_set=unordered(a) == unordered(b),
        same_end_state=_end_scene(ours) == _end_scene(theirs), first_difference=first, ours=len(a), theirs=len(b),
    )


def _causes(record: Mapping[str, Any], which: str) -> list[tuple[str, EventKey]]:
    """enables/prevents as (removed id, event key): enables name original events, prevents the variation's."""
    out = []
    for entry in record.get(which, []):
        (removed, event_id), = entry.items()
        output = record["original"] if which == "enables" else record["variations"][removed]
        node = next(n for n in output["causal_graph"]["nodes"] if n["id"] == event_id)
        out.append((removed, (node["type"], node["step"], tuple(node["objects"]))))
    return sorted(out)


@dataclass(frozen=True, slots=True)
class RecordAgreement:
    """One record against the reference: its original, each variation, and enables/prevents."""

    original: OutputAgreement
    variations: dict[str, OutputAgreement]
    same_variation_keys: bool
    same_enables: bool
    same_prevents: bool


def compare_records(ours: Mapping[str, Any], theirs: Mapping[str, Any]) -> RecordAgreement:
    """Compare our record of a scene with CRAFT's."""
    keys = list(theirs["variations"])
    variations = {k: compare_outputs(ours["variations"][k], theirs["variations"][k])
                  for k in keys if k in ours["variations"]}
    return RecordAgreement(
        original=compare_outputs(ours["original"], theirs["original"]), variations=variations,
        same_variation_keys=list(ours["variations"]) == keys,
        same_enables=_causes(ours, "enables") == _causes(theirs, "enables"),
        same_prevents=_causes(ours, "prevents") == _causes(theirs, "prevents"),
    )
