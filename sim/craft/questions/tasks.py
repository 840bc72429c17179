"""CRAFT VQA tasks: one task per question, `<video_index>:<question_index>`, split by category.

A question set is a folder with `questions.jsonl` and `scenes.jsonl` (each may be gzipped): the
dev set's formats. The shipped evaluation set (`sim/data/craft/eval/`, made by `vaora craft generate`)
is the default; the dev set in the reference folder loads the same way.
"""

from __future__ import annotations

import gzip
import json
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from sim.craft.questions.dataset import task_id
from sim.craft.questions.prompt import prompt_text
from sim.craft.questions.reference import CATEGORIES


class UnknownQuestionError(KeyError):
    """No question has this task id (the message names the id and how ids look)."""


@dataclass(frozen=True, slots=True)
class CraftQuestion:
    """One task: the question, its category and template, CRAFT's answer, and its video."""

    task_id: str
    video_index: int
    simulation_id: int
    category: str
    template_id: str
    question: str
    answer: str  # CRAFT's answer_str
    answer_type: str
    program: tuple[Mapping[str, Any], ...]


def shipped_dir() -> Path:
    """The shipped evaluation set's folder."""
    return Path(str(resources.files("sim") / "data" / "craft" / "eval"))


def _lines(folder: Path, name: str) -> list[dict]:
    for path, opener in ((folder / name, open), (folder / f"{name}.gz", gzip.open)):
        if path.exists():
            with opener(path, "rt", encoding="utf-8") as f:
                return [json.loads(line) for line in f if line.strip()]
    raise FileNotFoundError(f"{folder}: neither {name} nor {name}.gz (make one with `vaora craft generate`)")


class CraftTasks:
    """A question set and the scene specs of its videos, read once."""

    def __init__(self, folder: Path | None = None) -> None:
        folder = folder or shipped_dir()
        self.folder = folder
        self._questions: dict[str, CraftQuestion] = {}
        for q in _lines(folder, "questions.jsonl"):
            item = CraftQuestion(
                task_id=q.get("id") or task_id(q), video_index=int(q["video_index"]),
                simulation_id=int(q.get("simulation_id", 0)), category=q["category"],
                template_id=q["template_id"], question=q["question"], answer=str(q["answer_str"]),
                answer_type=q.get("answer_type", ""), program=tuple(q["program"]),
            )
            self._questions[item.task_id] = item
        self._scenes = {int(s["video_index"]): s for s in _lines(folder, "scenes.jsonl")}

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """Every question id, or those of one category (`splits()`)."""
        if split is not None and split not in CATEGORIES:
            raise ValueError(f"split: unknown {split!r}; known: {', '.join(CATEGORIES)}")
        return tuple(t for t, q in self._questions.items() if split is None or q.category == split)

    def splits(self) -> tuple[str, ...]:
        """The categories, CRAFT's order."""
        return CATEGORIES

    def question(self, task: str) -> CraftQuestion:
        """One question, or `UnknownQuestionError`."""
        try:
            return self._questions[task]
        except KeyError:
            raise UnknownQuestionError(
                f"task_id: no CRAFT question {task[:64]!r} (ids are <video_index>:<question_index>)"
            ) from None

    def scene_line(self, task: str) -> dict:
        """The `scenes.jsonl` line (video_index, simulation_id, scene_spec) of a question's video."""
        q = self.question(task)
        try:
            return self._scenes[q.video_index]
        except KeyError:
            raise UnknownQuestionError(f"task_id: {task!r}: its video {q.video_index} has no scene spec") from None

    def info(self, task: str) -> dict[str, Any]:
        """What `/tasks/craft/{id}` serves about a question: text, category, template, true answer, prompt."""
        q = self.question(task)
        return {"question": q.question, "category": q.category, "template_id": q.template_id,
                "answer": q.answer, "answer_type": q.answer_type, "video_index": q.video_index,
                "simulation_id": q.simulation_id, "prompt_text": prompt_text(q.question)}

    def prompt(self, task: str) -> str:
        """The appendix CRAFT prompt with this question."""
        return prompt_text(self.question(task).question)
