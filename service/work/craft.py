"""`/reward` for `env: "craft"`: a question's truth from the craft environment, scored by service.vaora.craft.

CRAFT tasks take no action and no expert: the reward is the final answer against the served truth,
r_G of the scene lines on the initial scene, and (preset `answer-rg-causal`) the causal lines against
the video's own rollout (`docs/craft.md`, "Scoring").
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, ClassVar

from service.errors import ItemError, item_error
from service.work.jobs import Done

CRAFT_ENV = "craft"
TRUTH_CACHE = 4096  # truths kept per worker (a GRPO group scores one question many times)
_TRUTHS: OrderedDict[tuple[str, bool], Any] = OrderedDict()


@dataclass(frozen=True, slots=True, eq=False)
class CraftRewardJob:
    """Score one completion of a CRAFT question (decided at the edge: task, preset)."""

    kind: ClassVar[str] = "craft_reward"
    completion: str
    preset: str
    task_id: str
    env: str = CRAFT_ENV


def _truth(task_id: str, causal: bool) -> Any:
    key = (task_id, causal)
    if key in _TRUTHS:
        _TRUTHS.move_to_end(key)
        return _TRUTHS[key]
    import sim
    from service.vaora.craft import CraftTruth, truth_from_record
    from sim.craft.questions import Record
    from sim.events import scene_objects
    from sim.outcome import Outcome

    env = sim.get(CRAFT_ENV)
    question = env.tasks.question(task_id)
    objects = Outcome(env=CRAFT_ENV, objects=scene_objects(env.scene(task_id)), task_id=task_id)
    if causal:
        from sim.craft.simulate import simulate_scene_line

        record = Record.from_dict(simulate_scene_line(env.scene_line(task_id), variations=False))
        truth = truth_from_record(question.answer, objects, record.names(),
                                  [(e.type, e.objects) for e in record.events])
    else:
        truth = CraftTruth(question.answer, objects)
    _TRUTHS[key] = truth
    if len(_TRUTHS) > TRUTH_CACHE:
        _TRUTHS.popitem(last=False)
    return truth


def run_craft_reward(job: CraftRewardJob) -> Done | ItemError:
    """The CRAFT breakdown of one completion (`service.vaora.craft.CraftBreakdown.to_dict`)."""
    from service.vaora.craft import CRAFT_PRESETS, score_craft
    from sim.craft.questions import UnknownQuestionError

    try:
        truth = _truth(job.task_id, CRAFT_PRESETS[job.preset].causal)
    except UnknownQuestionError as exc:
        return item_error("unknown_task", "task_id", str(exc.args[0]))
    value = score_craft(job.completion, truth, job.preset).to_dict()
    return Done({**value, "env": CRAFT_ENV, "task_id": job.task_id, "status": None, "expert": "none"},
                rollouts=int(CRAFT_PRESETS[job.preset].causal))
