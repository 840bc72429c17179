"""vaora_client.accuracy: the paper's CRAFT VQA table from scored answers."""

from __future__ import annotations

import json

import pytest

from vaora_client.accuracy import accuracy_table, correct_of, format_accuracy
from vaora_client.cli import main

# The paper's Table "CRAFT VQA", Qwen3-VL-8B-Instruct row: per-category accuracy and its overall.
PAPER = {"descriptive": 26.6, "counterfactual": 41.7, "enable": 40.7, "cause": 42.0, "prevent": 40.7}
PAPER_OVERALL = 38.34


def _lines() -> list[dict]:
    out = []
    for category, pct in PAPER.items():
        right = round(pct * 10)  # 1,000 questions per category, as the paper samples
        out += [{"task_id": f"{category}:{i}", "category": category, "correct": i < right} for i in range(1000)]
    return out


def test_overall_is_the_mean_of_categories_as_in_the_paper() -> None:
    rows = {r.name: r for r in accuracy_table(_lines())}
    for category, pct in PAPER.items():
        assert rows[category].accuracy == pytest.approx(pct)
        assert rows[category].questions == 1000
    assert rows["overall"].accuracy == pytest.approx(PAPER_OVERALL)
    assert rows["pooled"].accuracy == pytest.approx(100 * sum(round(p * 10) for p in PAPER.values()) / 5000)


def test_scored_lines_and_lookup() -> None:
    lines = [{"task_id": "1:0", "reward": {"answer_correct": 1.0}},
             {"task_id": "1:1", "reward": {"answer_correct": 0.0}},
             {"task_id": "1:2", "error": {"code": "bad"}}]
    rows = {r.name: r for r in accuracy_table(lines, {"1:0": "enable", "1:1": "enable", "1:2": "enable"})}
    assert (rows["enable"].questions, rows["enable"].correct) == (2, 1)
    assert correct_of({"correct": "yes"}) is None
    with pytest.raises(ValueError, match="no line"):
        accuracy_table([{"task_id": "x"}])


def test_table_layout() -> None:
    text = format_accuracy(accuracy_table(_lines()), "Qwen3-VL-8B-Instruct")
    head, _, body, *_ = text.splitlines()
    assert head == "| Method | Descriptive | Counterfactual | Enable | Causal | Prevent | Overall |"
    assert body == "| Qwen3-VL-8B-Instruct | 26.60 | 41.70 | 40.70 | 42.00 | 40.70 | 38.34 |"


def test_cli_prints_the_table(tmp_path, capsys) -> None:
    path = tmp_path / "answers.jsonl"
    path.write_text("".join(json.dumps(line) + "\n" for line in _lines()))
    assert main(["accuracy", "--input", str(path), "--method", "base"]) == 0
    assert "| base | 26.60 | 41.70 | 40.70 | 42.00 | 40.70 | 38.34 |" in capsys.readouterr().out
    assert main(["accuracy", "--input", str(path), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[-2]["name"] == "overall" and rows[-2]["accuracy"] == pytest.approx(PAPER_OVERALL)
