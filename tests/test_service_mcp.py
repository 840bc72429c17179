"""The MCP tools at /mcp, driven by the `mcp` SDK's own client against a real server: each tool's answer
equals the HTTP route it stands for (/tasks, /simulate, /reward, /feedback)."""

from __future__ import annotations

import asyncio
import base64
import json
import re

import httpx
import pytest
from mcp import Client

from tests.conftest import Server

TASK = "00006:166"
WRONG = "<action>[20, 20, 10]</action>"
RIGHT = "<scene_answer>[GREEN BALL] is at [LEFT] [71, 94] with size [24]</scene_answer> <action>[51, 39, 23]</action>"
TOOLS = {"list_tasks", "get_task", "simulate", "attempt", "reward"}
ERROR_PREFIX = re.compile(r"^Error executing tool \w+: ")


def call(server: Server, *calls: tuple[str, dict]) -> list:
    """Open one MCP session, list the tools, make the calls in order; (tools, results...)."""

    async def run() -> list:
        async with Client(server.url + "/mcp", read_timeout_seconds=120) as client:
            out = [(await client.list_tools()).tools]
            for name, arguments in calls:
                out.append(await client.call_tool(name, arguments))
            return out

    return asyncio.run(run())


def error_of(result) -> dict:
    assert result.is_error
    return json.loads(ERROR_PREFIX.sub("", result.content[0].text))["error"]


def test_tools_are_listed_with_json_schemas(server: Server) -> None:
    (tools,) = call(server)
    assert {tool.name for tool in tools} == TOOLS
    for tool in tools:
        assert re.fullmatch(r"[a-zA-Z0-9_-]{1,64}", tool.name)
        assert tool.input_schema["type"] == "object" and tool.description
    schema = {tool.name: tool.input_schema for tool in tools}
    assert schema["simulate"]["required"] == ["task_id", "action"]
    assert schema["reward"]["properties"]["expert"]["anyOf"][0]["enum"] == ["dqn", "mc", "hybrid", "sim", "none"]


def test_list_get_simulate_and_reward_equal_the_http_routes(server: Server, http: httpx.Client) -> None:
    _, listed, task, simulated, scored, bad = call(
        server, ("list_tasks", {"split": "cross1-test", "limit": 5}), ("get_task", {"task_id": TASK}),
        ("simulate", {"task_id": TASK, "action": [51, 39, 23], "action_space": "pixel"}),
        ("reward", {"task_id": TASK, "completion": RIGHT, "expert": "sim"}),
        ("simulate", {"task_id": "99999:999", "action": [0.5, 0.5, 0.5]}))
    routes = http.get("/tasks", params={"split": "cross1-test"}).json()
    page = json.loads(listed.content[0].text)
    assert page["task_ids"] == routes["task_ids"][:5] and page["count"] == routes["count"]
    text, image = task.content
    assert text.text == http.get(f"/tasks/phyre/{TASK}/prompt").json()["prompt"]
    assert image.type == "image" and image.mime_type == "image/png"
    assert base64.b64decode(image.data) == http.get(f"/tasks/phyre/{TASK}/image.png").content
    outcome = http.post("/simulate", json={"task_id": TASK, "action": [51, 39, 23], "action_space": "pixel"}).json()
    assert json.loads(simulated.content[0].text) == outcome and outcome["status"] == "SOLVED"
    breakdown = http.post("/reward", json={"task_id": TASK, "completion": RIGHT, "expert": "sim"}).json()
    assert json.loads(scored.content[0].text) == breakdown
    error = error_of(bad)
    assert (error["code"], error["field"], error["status"]) == ("unknown_task", "task_id", 404)


def test_attempts_play_an_episode_equal_to_feedback(server: Server, http: httpx.Client) -> None:
    _, first = call(server, ("attempt", {"task_id": TASK, "completion": WRONG, "expert": "sim"}))
    summary = json.loads(first.content[1].text)
    _, second, late, unknown, mixed = call(
        server, ("attempt", {"episode_id": summary["episode_id"], "completion": RIGHT}),
        ("attempt", {"episode_id": summary["episode_id"], "completion": RIGHT}),
        ("attempt", {"episode_id": "nope", "completion": RIGHT}),
        ("attempt", {"episode_id": summary["episode_id"], "task_id": TASK, "completion": RIGHT}))
    attempts = [{"completion": WRONG}, {"completion": RIGHT}]
    expected = [http.post("/feedback", json={"task_id": TASK, "expert": "sim", "attempts": attempts[:k]}).json()
                for k in (1, 2)]
    for result, want, done in ((first, expected[0], False), (second, expected[1], True)):
        text, data, *frames = result.content
        got = json.loads(data.text)
        assert text.text == want["text"]
        assert got["episode"] == want["episode"] and got["reward"] == want["reward"]
        assert got["episode_reward"] == pytest.approx(want["episode"]["score"]) and got["done"] is done
        assert [base64.b64decode(f.data) for f in frames] == [base64.b64decode(f["png"]) for f in want["frames"]]
    assert error_of(late)["code"] == "episode_done"
    assert error_of(unknown)["code"] == "unknown_episode"
    assert error_of(mixed)["field"] == "episode_id"


@pytest.mark.parametrize(("arguments", "needle"), [
    ({"task_id": TASK, "action": []}, "action"),  # below the schema's minItems
    ({"task_id": TASK}, "action"),  # a required argument missing
])
def test_bad_arguments_are_tool_errors(server: Server, arguments: dict, needle: str) -> None:
    _, result = call(server, ("simulate", arguments))
    assert result.is_error and needle in result.content[0].text
