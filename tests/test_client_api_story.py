"""One action-space story and Virtual Tools in the API, as a client sees them on a real server: every
answer says which space it read, an out-of-range action that fits the other space gets a hint, the
feedback text names the range of the space used; tasks list their tools, prompts per tool, rows per tool."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from conftest import ROOT, Server
from vaora_client import Client

PIXELS = [51, 39, 23]  # the paper trace's solving action on 00006:166, in image pixels


def post(server: Server, path: str, body: dict) -> dict:
    answer = httpx.post(server.url + path, json=body, timeout=120)
    assert answer.status_code == 200, answer.text
    return answer.json()


def test_simulate_says_which_space_it_read_and_hints_the_other(server: Server) -> None:
    default = post(server, "/simulate", {"task_id": "00006:166", "action": PIXELS})
    assert default["status"] == "INVALID" and default["invalid_reason"] == "out_of_range"
    assert default["action_space"] == "normalized"  # the default, now said
    assert '"action_space": "pixel"' in default["action_space_hint"]
    pixel = post(server, "/simulate", {"task_id": "00006:166", "action": PIXELS, "action_space": "pixel"})
    assert pixel["status"] == "SOLVED" and pixel["action_space"] == "pixel" and "action_space_hint" not in pixel
    # Out of range in both spaces: no space to suggest
    nowhere = post(server, "/simulate", {"task_id": "00006:166", "action": [900, 900, 900]})
    assert nowhere["status"] == "INVALID" and nowhere["action_space_hint"] is None


def test_feedback_text_names_the_range_of_the_space_used(server: Server) -> None:
    bare = post(server, "/feedback", {"task_id": "00006:166", "expert": "sim", "frames": False,
                                      "attempts": [{"action": PIXELS}]})
    assert bare["outcome"]["action_space"] == "normalized" and bare["outcome"]["action_space_hint"]
    assert "normalized action space (x, y, r in [0, 1])" in bare["text"] and "[0, 255]" not in bare["text"]
    far = post(server, "/feedback", {"task_id": "00006:166", "expert": "sim", "frames": False,
                                     "attempts": [{"completion": "<action>[300, 10, 5]</action>"}]})
    assert far["action_space"] == "pixel" and "pixel action space (x, y in [0, 255]" in far["text"]
    assert bare["action_space"] == "normalized"


def test_reward_says_it_read_pixels(server: Server) -> None:
    answer = post(server, "/reward", {"task_id": "00006:166", "expert": "sim",
                                      "completion": "<action>[51, 39, 23]</action>"})
    assert answer["action_space"] == "pixel" and answer["success"] is True


def test_vtools_tasks_list_their_tools_and_prompts_follow_the_tool(server: Server) -> None:
    with Client(server.url) as client:
        info = client.task("vtools", "Basic")
        assert info.tools == ("obj1", "obj2", "obj3") and info.raw["default_tool"] == "obj1"
        assert all(t["shape"] for t in info.raw["tools"])
        goal = info.raw["goal"]  # the description names the goal as the image and the prompt do
        assert info.description.startswith(f"Get the [{goal['object1']}] into the [{goal['object2']}]")
        first, second = client.prompt("vtools", "Basic"), client.prompt("vtools", "Basic", tool="obj2")
        assert first.tool == "obj1" and second.tool == "obj2" and first.text != second.text
        shapes = {t["name"]: t["shape"] for t in info.raw["tools"]}
        assert shapes["obj2"] in second.text and shapes["obj1"] in first.text
        assert client.task("phyre", "00006:166").tools == ()


def test_dataset_writes_a_row_per_vtools_tool(server: Server, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    run = subprocess.run(
        [sys.executable, "-m", "vaora_client.cli", "dataset", "--url", server.url, "--env", "vtools",
         "--split", "original", "--limit", "1", "--format", "verl", "--out", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    rows = pq.read_table(tmp_path / "verl" / "original.parquet").to_pylist()
    assert [r["extra_info"]["tool"] for r in rows] == ["obj1", "obj2", "obj3"]
    assert len({r["prompt"][0]["content"] for r in rows}) == 3  # each prompt describes its own tool
    text = rows[0]["prompt"][0]["content"]
    assert text.count("<image>") == 1 and "This is the input scene: <image>" in text  # where the prompt has it
    again = subprocess.run(
        [sys.executable, "-m", "vaora_client.cli", "dataset", "--url", server.url, "--env", "vtools",
         "--split", "original", "--limit", "1", "--format", "verl", "--out", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert again.returncode == 2 and "--overwrite" in again.stderr
    manifest = json.loads((tmp_path / "manifest-vtools-original.json").read_text())
    assert manifest["rows"] == 3
