"""env craft over HTTP: the question list by category, one question with its truth, image, prompt, /reward.

The truths come from the question set the server serves (the shipped evaluation set, else the dev set
in the reference folder), read here from the same files by `CraftTasks`, not from the server.
"""

from __future__ import annotations

import io

import httpx
import pytest
from PIL import Image

from sim.craft.questions import CATEGORIES, CraftTasks, prompt_text
from sim.craft.questions.tasks import shipped_dir
from sim.craft.reference import reference_dir


@pytest.fixture(scope="module")
def tasks() -> CraftTasks:
    shipped = shipped_dir()
    return CraftTasks(shipped if any(shipped.glob("questions.jsonl*")) else reference_dir())


def _reply(text: str) -> str:
    return f"<scene_reasoning>r</scene_reasoning>\n<final_answer>{text}</final_answer>"


WRONG = {"True": "false", "False": "true"}


def test_list_by_category(http: httpx.Client, tasks: CraftTasks) -> None:
    body = http.get("/tasks", params={"env": "craft"}).json()
    assert body["splits"] == list(CATEGORIES)
    assert body["count"] == len(tasks.task_ids())
    for category in CATEGORIES:
        got = http.get("/tasks", params={"env": "craft", "split": category}).json()
        assert got["task_ids"] == list(tasks.task_ids(category))
    bad = http.get("/tasks", params={"env": "craft", "split": "nope"})
    assert bad.status_code == 422 and "descriptive" in bad.text


def test_one_question_image_and_prompt(http: httpx.Client, tasks: CraftTasks) -> None:
    tid = tasks.task_ids("counterfactual")[0]
    q = tasks.question(tid)
    body = http.get(f"/tasks/craft/{tid}").json()
    info = body["question"]
    assert (info["question"], info["category"], info["answer"]) == (q.question, q.category, q.answer)
    assert info["prompt_text"] == prompt_text(q.question)
    assert http.get(f"/tasks/craft/{tid}/prompt").json()["prompt"] == prompt_text(q.question)
    png = http.get(f"/tasks/craft/{tid}/image.png")
    assert png.status_code == 200 and Image.open(io.BytesIO(png.content)).size == (256, 256)
    assert http.get("/tasks/craft/99999:0").status_code == 404


def test_reward_true_answer_pays_one_wrong_pays_zero(http: httpx.Client, tasks: CraftTasks) -> None:
    items, expected = [], []
    for category in CATEGORIES:
        for tid in tasks.task_ids(category)[:4]:
            truth = tasks.question(tid).answer
            wrong = WRONG.get(truth, "7" if truth != "7" else "8")
            items += [{"env": "craft", "task_id": tid, "completion": _reply(truth.lower()), "reward": "answer"},
                      {"env": "craft", "task_id": tid, "completion": _reply(wrong), "reward": "answer"}]
            expected += [1.0, 0.0]
    results = http.post("/reward", json={"items": items}).json()["results"]
    assert [r["answer_correct"] for r in results] == expected
    assert all(r["reward_version"].startswith("craft-reward/") for r in results)


def test_reward_errors_are_typed(http: httpx.Client, tasks: CraftTasks) -> None:
    tid = tasks.task_ids()[0]
    r = http.post("/reward", json={"env": "craft", "task_id": tid, "completion": "x", "reward": "vaora"})
    assert r.status_code == 422 and "answer-rg" in r.text
    r = http.post("/reward", json={"env": "phyre", "task_id": "00000:000", "completion": "x", "reward": "answer"})
    assert r.status_code == 422 and "craft preset" in r.text
    r = http.post("/reward", json={"env": "craft", "task_id": "nope", "completion": "x"})
    assert r.status_code in (404, 422)
    ok = http.post("/reward", json={"env": "craft", "task_id": tid, "completion": _reply("x")}).json()
    assert ok["reward"] == "answer-rg" and ok["answer_correct"] == 0.0


def test_simulate_replays_the_video(http: httpx.Client, tasks: CraftTasks) -> None:
    tid = tasks.task_ids()[0]
    r = http.post("/simulate", json={"env": "craft", "task_id": tid, "action": []})
    assert r.status_code == 200, r.text
    assert r.json()["objects"]
    assert http.post("/simulate", json={"env": "craft", "task_id": tid}).status_code == 200  # no action at all
    refused = http.post("/simulate", json={"env": "craft", "task_id": tid, "action": [1, 2, 3]})
    assert refused.status_code == 422 and "action" in refused.text
    phyre = http.post("/simulate", json={"env": "phyre", "task_id": "00000:000", "action": []})
    assert phyre.status_code == 422 and "3 numbers" in phyre.text


def test_client_dataset_export_of_a_category(server, tasks: CraftTasks) -> None:
    """`vaora-client dataset --env craft --split enable`: verl rows carry the question's prompt and image."""
    import asyncio

    from vaora_client import AsyncClient
    from vaora_client.datasets import fetch_rows, trl_rows, verl_rows

    async def rows() -> list:
        async with AsyncClient(server.url) as client:
            return await fetch_rows(client, "craft", "enable", limit=2)

    got = asyncio.run(rows())
    assert [r.task_id for r in got] == list(tasks.task_ids("enable")[:2])
    verl = verl_rows(got)
    for row, r in zip(verl, got, strict=True):
        text = row["prompt"][0]["content"]
        assert text.count("<image>") == 1 and f"Question: {tasks.question(r.task_id).question}\n" in text
        assert row["images"][0]["bytes"][:8] == b"\x89PNG\r\n\x1a\n"
        assert row["extra_info"]["split"] == "enable"
    assert trl_rows(got)["env"] == ["craft", "craft"]


def test_score_then_accuracy_through_the_client(server, tasks: CraftTasks, tmp_path, capsys) -> None:
    """completions -> `vaora-client score` -> `vaora-client accuracy`: the table counts right answers."""
    import json

    from vaora_client.cli import main as client

    lines = []
    for category in ("descriptive", "enable"):
        for k, tid in enumerate(tasks.task_ids(category)[:3]):
            truth = tasks.question(tid).answer
            text = truth if k < 2 else WRONG.get(truth, "9")  # 2 of 3 right per category
            lines.append({"env": "craft", "task_id": tid, "completion": _reply(text), "reward": "answer",
                          "category": category})
    src, scored = tmp_path / "c.jsonl", tmp_path / "s.jsonl"
    src.write_text("".join(json.dumps(x) + "\n" for x in lines))
    assert client(["score", "--url", server.url, "--input", str(src), "--output", str(scored), "--no-progress"]) == 0
    capsys.readouterr()
    assert client(["accuracy", "--input", str(scored), "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["descriptive"]["correct"] == 2 and rows["enable"]["correct"] == 2
    assert rows["overall"]["accuracy"] == pytest.approx(100 * 2 / 3)
