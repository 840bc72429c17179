"""The shipped CRAFT evaluation set (sim/data/craft/eval/): complete, well-formed and balanced."""

from __future__ import annotations

import gzip
import json
from collections import Counter, defaultdict

import pytest

from sim.craft.questions import CATEGORIES, CraftTasks, prompt_text
from sim.craft.questions.baselines import baseline_table
from sim.craft.questions.dataset import PER_CATEGORY
from sim.craft.questions.filters import BASKET_COLLISION_TEMPLATES
from sim.craft.questions.tasks import shipped_dir

FOLDER = shipped_dir()


def _read(name: str) -> list[dict]:
    with gzip.open(FOLDER / name, "rt", encoding="utf-8") as f:
        return [json.loads(line) for line in f]


@pytest.fixture(scope="module")
def questions() -> list[dict]:
    return _read("questions.jsonl.gz")


def test_every_category_has_its_sample(questions: list[dict]) -> None:
    counts = Counter(q["category"] for q in questions)
    summary = json.loads((FOLDER / "summary.json").read_text())
    for category in CATEGORIES:
        pool = summary["pool"][category]["questions"]
        assert counts[category] == summary["set"][category]["questions"]
        assert counts[category] > 0
        # the paper's 1,000 per category, unless CRAFT's balancing left fewer
        assert counts[category] == PER_CATEGORY or counts[category] < PER_CATEGORY <= pool


def test_questions_are_well_formed(questions: list[dict]) -> None:
    ids = [q["id"] for q in questions]
    assert len(set(ids)) == len(ids)
    scenes = {s["video_index"] for s in _read("scenes.jsonl.gz")}
    for q in questions:
        assert q["id"] == f"{q['video_index']}:{q['question_index']}"
        assert q["video_index"] in scenes
        assert q["template_id"] not in BASKET_COLLISION_TEMPLATES
        assert q["answer_str"] == str(q["answer"])
        assert q["template_id"].startswith(q["category"] + "_")
    tasks = CraftTasks(FOLDER)
    q = questions[0]
    assert tasks.prompt(q["id"]) == prompt_text(q["question"])


def test_booleans_are_balanced_and_blind_guessing_stays_near_chance(questions: list[dict]) -> None:
    """CRAFT balances answers within (scene type, template); so True and False are near even in each
    Boolean template, and a blind majority guess stays near chance (1/2 for Booleans, less for counts)."""
    by_template: dict[str, Counter[str]] = defaultdict(Counter)
    for q in questions:
        if q["answer_type"] == "Boolean":
            by_template[q["template_id"]][q["answer_str"]] += 1
    for template, answers in by_template.items():
        n = sum(answers.values())
        if n >= 40:
            assert 0.35 <= answers["True"] / n <= 0.65, (template, answers)
    table = baseline_table(questions)
    for category in CATEGORIES:
        assert table[category]["majority"] < 65.0, (category, table[category])
