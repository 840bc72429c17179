"""`vaora craft answer|generate|baselines` and the evaluation-set driver (sim/craft/questions/build.py)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest

from service.commands.main import main
from sim.craft.questions import Record, execute, read_jsonl, reference_dir
from sim.craft.questions.baselines import baseline_table


def _write(path: Path, rows: list[dict]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def dev() -> tuple[list[dict], list[dict], list[dict]]:
    sims = read_jsonl("simulations.jsonl")[:3]
    keep = {s["video_index"] for s in sims}
    scenes = [s for s in read_jsonl("scenes.jsonl") if s["video_index"] in keep]
    questions = [q for q in read_jsonl("questions.jsonl") if q["video_index"] in keep]
    return sims, scenes, questions


def _read(path: Path) -> list[dict]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as f:
        return [json.loads(line) for line in f]


def _answer(tmp_path: Path, flag: str, data: list[dict], questions: list[dict]) -> list[dict]:
    out = tmp_path / f"out{flag}.jsonl"
    assert main(["craft", "answer", flag, str(_write(tmp_path / "in.jsonl", data)),
                 "--questions", str(_write(tmp_path / "q.jsonl", questions)), "--output", str(out)]) == 0
    lines = _read(out)
    assert len(lines) == len(questions)
    assert [ln["question"] for ln in lines] == [x["question"] for x in questions]
    return lines


def test_answer_on_crafts_records(tmp_path: Path, dev) -> None:
    sims, _, questions = dev
    lines = _answer(tmp_path, "--records", sims, questions)
    assert all(ln["agree"] and ln["answer"] == x["answer_str"] for ln, x in zip(lines, questions, strict=True))


def test_answer_on_our_rollouts(tmp_path: Path, dev) -> None:
    """`--scenes` answers on our own rollouts: the engine's answers on those records, computed here."""
    from sim.craft.simulate import simulate_scene_line

    _, scenes, questions = dev
    lines = _answer(tmp_path, "--scenes", scenes, questions)
    ours = {s["video_index"]: Record.from_dict(simulate_scene_line(s)) for s in scenes}
    for ln, q in zip(lines, questions, strict=True):
        value = execute(q["program"], ours[q["video_index"]])
        assert ln["answer"] == str(value) if ln["error"] is None else ln["answer"] in (None, "INVALID")
        assert ln["agree"] == (ln["answer"] == q["answer_str"] and ln["error"] is None)
    # Box2D 2.3.0 (PyPI) is not CRAFT's 33af62e: rollouts part by chaos, ~3.5% of answers flip on the
    # dev set (docs/craft.md "Fidelity"); three videos must still agree far above chance.
    assert sum(ln["agree"] for ln in lines) >= 0.8 * len(lines)


def test_answer_needs_one_source(tmp_path: Path, capsys) -> None:
    q = _write(tmp_path / "q.jsonl", [])
    assert main(["craft", "answer", "--questions", str(q), "--output", str(tmp_path / "o.jsonl")]) == 2
    assert "--scenes" in capsys.readouterr().err


def test_generate_from_records_is_reproducible_and_resumes(tmp_path: Path, dev) -> None:
    sims, _, _ = dev
    records = _write(tmp_path / "sims.jsonl", sims)
    args = ["craft", "generate", "--seed", "5", "--records", str(records), "--per-category", "1000",
            "--no-balance"]
    assert main([*args, "--output", str(tmp_path / "a")]) == 0
    first = (tmp_path / "a" / "questions.jsonl.gz").read_bytes()
    assert main([*args, "--output", str(tmp_path / "a")]) == 0  # resumes: nothing new, same bytes
    assert (tmp_path / "a" / "questions.jsonl.gz").read_bytes() == first
    assert main([*args, "--output", str(tmp_path / "b")]) == 0  # a fresh run: the same set
    assert (tmp_path / "b" / "questions.jsonl.gz").read_bytes() == first
    by_video = {s["video_index"]: Record.from_dict(s) for s in sims}
    made = _read(tmp_path / "a" / "questions.jsonl.gz")
    assert made and {q["video_index"] for q in made} <= set(by_video)
    for q in made:
        assert q["id"] == f"{q['video_index']}:{q['question_index']}"
        assert str(execute(q["program"], by_video[q["video_index"]])) == q["answer_str"]
        assert q["template_id"] not in {"descriptive_12", "enable_2", "counterfactual_8"}  # post-processed
    scenes = _read(tmp_path / "a" / "scenes.jsonl.gz")
    assert sorted(s["video_index"] for s in scenes) == sorted({q["video_index"] for q in made})


def test_generate_with_physics(tmp_path: Path) -> None:
    out = tmp_path / "set"
    assert main(["craft", "generate", "--seed", "1", "--videos", "2", "--output", str(out), "--no-balance"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["videos"] == 2
    scenes = {s["video_index"]: s for s in _read(out / "scenes.jsonl.gz")}
    assert {s["simulation_id"] for s in scenes.values()} <= {1, 2}
    from sim.craft.simulate import simulate_scene_line

    for q in _read(out / "questions.jsonl.gz"):
        rec = Record.from_dict(simulate_scene_line(scenes[q["video_index"]]))
        assert str(execute(q["program"], rec)) == q["answer_str"]


def test_baselines_by_hand() -> None:
    rows = [  # template t: answers on even videos 0,0,1 ; on odd videos 0,1
        {"video_index": 0, "category": "enable", "template_id": "t", "answer_str": "0"},
        {"video_index": 2, "category": "enable", "template_id": "t", "answer_str": "0"},
        {"video_index": 4, "category": "enable", "template_id": "t", "answer_str": "1"},
        {"video_index": 1, "category": "enable", "template_id": "t", "answer_str": "0"},
        {"video_index": 3, "category": "enable", "template_id": "t", "answer_str": "1"},
    ]
    table = baseline_table(rows)
    # even videos guess from odd ("0" and "1" tie: "0" first by name) -> 2 of 3 right; odd videos guess
    # from even (majority "0") -> 1 of 2. Random: 1/2 per question wherever the answer was seen.
    assert table["enable"]["majority"] == pytest.approx(100 * 3 / 5)
    assert table["enable"]["random"] == pytest.approx(50.0)
    assert table["overall"]["majority"] == pytest.approx(table["enable"]["majority"])


def test_reference_folder_is_where_the_setting_says() -> None:
    assert (reference_dir() / "questions.jsonl").is_file()
