"""CRAFT's three question filters: the perturbation sieve, the pre-balancing post-process, balancing.

Rules read in hucvl/craft 85c50b2 (`docs/craft.md` has the details and line references):
- sieve (`framework/dataset.py` DatasetGenerator, `framework/simulation.py` Perturbator): a question
  survives when its answer is unchanged on each noisy re-run; the re-answer uses the original run's
  events and scenes and only the noisy run's variations;
- post-process (`framework/pipeline.py` PreBalancingPostProcessStage): drop the basket-collision
  templates, shape questions in a scene with one dynamic shape, and questions naming hexagons;
- balancing (`BalancingStage(purge_single_answers=True)`, `framework/balance.py`,
  `framework/dataset.py` imblearn_random_undersampling): within each (simulation_id, template_id),
  counts 3..10 pass untouched, a group with one answer is dropped, the other answers are randomly
  undersampled to the rarest one's count.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from sim.craft.questions.answers import answer_one
from sim.craft.questions.record import Record

# PreBalancingPostProcessStage: collisions with the basket are dropped "to avoid ambiguity".
BASKET_COLLISION_TEMPLATES = frozenset({
    "cause_2", "cause_5", "counterfactual_2", "counterfactual_5", "counterfactual_8",
    "descriptive_12", "descriptive_13", "descriptive_14", "descriptive_15", "descriptive_20",
    "descriptive_21", "descriptive_30", "descriptive_31", "descriptive_36", "descriptive_37",
    "enable_2", "enable_5", "prevent_2", "prevent_5",
})
# balance.py answer_discard_strategy: numeric answers in range(3, 11) are never undersampled.
UNBALANCED_COUNTS = range(3, 11)
# dataset.py DatasetGenerationConfig / craft_10000_config.json perturbation_config.amount
PERTURBATION_AMOUNT = 0.02
# ObjectState.h AddNoiseToDynamicObject: positions move by this times r times vx_old/vx_new
POSITION_NOISE = 0.2


def perturb_spec(spec: Mapping[str, Any], rng: np.random.Generator, amount: float = PERTURBATION_AMOUNT) -> dict:
    """A scene spec with CRAFT's noise on each dynamic body (the sieve's re-run input).

    Each dynamic body draws r in [-1, 1]; angle, vx and vy are scaled by (1 + amount*r); x and y both
    move by 0.2*r*(vx_old/vx_new) (so a body with vx = 0 keeps its place).
    """
    out = {**spec, "objects": []}
    for o in spec["objects"]:
        o = dict(o)
        if o.get("bodyType") == 2:
            r = float(rng.uniform(-1.0, 1.0))
            scale = 1.0 + amount * r
            vx, vy = o["2dLinearVelocity"]
            o["angle"] = o["angle"] * scale
            o["2dLinearVelocity"] = [vx * scale, vy * scale]
            shift = POSITION_NOISE * r * (vx / (vx * scale)) if vx != 0 else 0.0
            o["2dCoords"] = [o["2dCoords"][0] + shift, o["2dCoords"][1] + shift]
        out["objects"].append(o)
    return out


def sieve(questions: Sequence[Mapping[str, Any]], record: Record, perturbed: Iterable[Record]) -> list[Mapping]:
    """The questions whose answers hold on every perturbed run's variations."""
    keep = list(questions)
    for noisy in perturbed:
        mixed = dataclasses.replace(record, variations=noisy.variations)
        keep = [q for q in keep if (r := answer_one(q, mixed)).error is None and r.answer == str(q["answer_str"])]
    return keep


def post_process(questions: Iterable[Mapping[str, Any]], record: Record) -> list[Mapping]:
    """CRAFT's pre-balancing post-process of one video's questions."""
    one_shape = len({o.shape for o in record.dynamic()}) <= 1
    return [
        q for q in questions
        if q["template_id"] not in BASKET_COLLISION_TEMPLATES
        and not (one_shape and q.get("answer_type") == "Shape")
        and "hexagon" not in q["question"]
    ]


def balance(questions: Sequence[Mapping[str, Any]], rng: np.random.Generator) -> list[Mapping]:
    """CRAFT's balancing over a whole question set; keeps the input order of the survivors."""
    groups: dict[tuple[Any, str], list[int]] = defaultdict(list)
    for i, q in enumerate(questions):
        groups[(q["simulation_id"], q["template_id"])].append(i)
    kept: set[int] = set()
    for _, members in sorted(groups.items(), key=lambda kv: (str(kv[0][0]), kv[0][1])):
        by_answer: dict[str, list[int]] = defaultdict(list)
        for i in members:
            by_answer[str(questions[i]["answer_str"])].append(i)
        if len(by_answer) <= 1:
            continue  # purge_single_answers
        passed = [a for a in by_answer if a.isdigit() and int(a) in UNBALANCED_COUNTS]
        for a in passed:
            kept.update(by_answer.pop(a))
        if len(by_answer) <= 1:  # nothing left to balance among: CRAFT keeps the group as it is
            kept.update(i for idx in by_answer.values() for i in idx)
            continue
        n = min(len(v) for v in by_answer.values())
        for a in sorted(by_answer):
            idx = by_answer[a]
            kept.update(idx[int(k)] for k in rng.choice(len(idx), size=n, replace=False))
    return [q for i, q in enumerate(questions) if i in kept]
