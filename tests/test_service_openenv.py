"""OpenEnv's wire protocol on a real server (raw WebSocket and HTTP): episodes equal `/feedback`, every
session error is a typed message on a socket that stays open, sessions are bounded, idle-reaped, and
survive a dropped socket and a dead worker. (openenv-core's own client: tests/test_openenv_client.py.)"""

from __future__ import annotations

import base64
import json
import os
import signal
import time
from collections.abc import Iterator

import httpx
import pytest
from websockets.sync.client import connect

from tests.conftest import Server, start_server

TASK = "00006:166"
SOLVING = [51, 39, 23]  # a pixel action that solves 00006:166 (README; checked against /simulate below)
WRONG = "<action>[20, 20, 10]</action>"
RIGHT = "<scene_answer>[GREEN BALL] is at [LEFT] [71, 94] with size [24]</scene_answer> <action>[51, 39, 23]</action>"


def ws_url(server: Server) -> str:
    return server.url.replace("http://", "ws://") + "/ws"


class Socket:
    """One OpenEnv socket: send `{type, data}`, read the reply."""

    def __init__(self, server: Server) -> None:
        self._connection = connect(ws_url(server), max_size=2**24, open_timeout=10)
        self.ws = self._connection.__enter__()

    def ask(self, kind: str, data: dict | None = None) -> dict:
        self.ws.send(json.dumps({"type": kind} if data is None else {"type": kind, "data": data}))
        return json.loads(self.ws.recv(timeout=120))

    def close(self) -> None:
        self._connection.__exit__(None, None, None)


@pytest.fixture
def sock(server: Server) -> Iterator[Socket]:
    socket = Socket(server)
    yield socket
    socket.close()


def feedback(http: httpx.Client, attempts: list[dict]) -> dict:
    response = http.post("/feedback", json={"task_id": TASK, "expert": "sim", "attempts": attempts})
    assert response.status_code == 200, response.text
    return response.json()


def test_an_episode_over_the_socket_equals_feedback(sock: Socket, http: httpx.Client) -> None:
    assert http.post("/simulate", json={"task_id": TASK, "action": SOLVING, "action_space": "pixel"}
                     ).json()["status"] == "SOLVED"
    start = sock.ask("reset", {"task_id": TASK, "expert": "sim", "max_attempts": 3})
    assert start["type"] == "observation" and start["data"]["reward"] is None and not start["data"]["done"]
    obs = start["data"]["observation"]
    assert obs["prompt"] == http.get(f"/tasks/phyre/{TASK}/prompt").json()["prompt"]
    assert base64.b64decode(obs["image"]) == http.get(f"/tasks/phyre/{TASK}/image.png").content
    attempts = []
    for completion, solved in ((WRONG, False), (RIGHT, True)):
        attempts.append({"completion": completion})
        reply = sock.ask("step", {"completion": completion})["data"]
        expected = feedback(http, attempts)
        assert reply["reward"] == pytest.approx(expected["episode"]["score"])
        assert reply["done"] is solved
        assert reply["observation"]["text"] == expected["text"]
        assert reply["observation"]["metadata"]["reward"] == expected["reward"]
        assert reply["observation"]["metadata"]["episode"] == expected["episode"]
        assert [f["name"] for f in reply["observation"]["frames"]] == [f["name"] for f in expected["frames"]]
    # Solved on the 2nd attempt with the simulator as the expert (p = 1): gated = 0.8^(2-1).
    assert expected["episode"]["gated"] == pytest.approx(0.8)
    state = sock.ask("state")
    assert state["type"] == "state"
    assert state["data"]["step_count"] == 2 and state["data"]["attempts"] == attempts
    assert state["data"]["done"] and state["data"]["solved"]
    late = sock.ask("step", {"completion": RIGHT})
    assert late["type"] == "error" and late["data"]["error"]["code"] == "episode_done"
    assert sock.ask("state")["data"]["step_count"] == 2  # the socket is still usable


def test_a_bare_action_attempt_has_no_episode_reward(sock: Socket, http: httpx.Client) -> None:
    sock.ask("reset", {"task_id": TASK, "expert": "sim"})
    reply = sock.ask("step", {"action": SOLVING, "action_space": "pixel"})["data"]
    expected = feedback(http, [{"action": SOLVING, "action_space": "pixel"}])
    assert expected["episode"] is None and reply["reward"] is None  # /feedback scores completions only
    assert reply["done"] and reply["observation"]["status"] == "SOLVED"
    assert reply["observation"]["text"] == expected["text"]


@pytest.mark.parametrize(("kind", "data", "code", "field"), [
    ("step", {"completion": WRONG}, "no_episode", "type"),
    ("state", None, "no_episode", "type"),
    ("reset", {"task_id": "99999:999"}, "unknown_task", "task_id"),
    ("reset", {"task_id": TASK, "max_attemps": 2}, "unknown_field", "max_attemps"),
    ("reset", {"task_id": TASK, "max_attempts": 17}, "invalid", "max_attempts"),
    ("reset", {"split": "cross9-test"}, "unknown_split", "split"),
    ("reset", {"env": "vtools", "task_id": "Basic", "expert": "dqn"}, "expert_unsupported", "expert"),
    ("reset", {"episode_id": "nope", "resume": True}, "unknown_episode", "episode_id"),
    ("frobnicate", {}, "invalid", "type"),
])
def test_session_errors_are_typed_messages_on_an_open_socket(
    sock: Socket, kind: str, data: dict | None, code: str, field: str
) -> None:
    reply = sock.ask(kind, data)
    assert reply["type"] == "error", reply
    error = reply["data"]["error"]
    assert (error["code"], error["field"]) == (code, field), error
    assert reply["data"]["message"] == error["message"] and reply["data"]["code"].isupper()
    assert sock.ask("reset", {"task_id": TASK})["type"] == "observation"  # still open and usable


def test_a_bad_action_names_its_field_and_is_not_recorded(sock: Socket) -> None:
    sock.ask("reset", {"task_id": TASK, "expert": "sim"})
    for data, field in (({"completion": WRONG, "action": SOLVING}, "action"),
                        ({"action": ["x"]}, "action.action.0"), ({"actoin": SOLVING}, "action.actoin")):
        reply = sock.ask("step", data)
        assert reply["type"] == "error" and reply["data"]["error"]["field"] == field, reply
        assert reply["data"]["code"] == "VALIDATION_ERROR"
    assert sock.ask("state")["data"]["step_count"] == 0
    ws = sock.ws
    ws.send("not json")
    assert json.loads(ws.recv(timeout=30))["data"]["code"] == "INVALID_JSON"


def test_a_dropped_socket_resumes_its_episode(server: Server, http: httpx.Client) -> None:
    first = Socket(server)
    episode_id = first.ask("reset", {"task_id": TASK, "expert": "sim"})["data"]["observation"]["episode_id"]
    first.ask("step", {"completion": WRONG})
    first.ws.close()  # dropped: no "close" message, so the episode stays stored
    second = Socket(server)
    try:
        back = second.ask("reset", {"episode_id": episode_id, "resume": True})["data"]
        assert back["observation"]["turn"] == 1 and back["observation"]["episode_id"] == episode_id
        reply = second.ask("step", {"completion": RIGHT})["data"]
        expected = feedback(http, [{"completion": WRONG}, {"completion": RIGHT}])
        assert reply["reward"] == pytest.approx(expected["episode"]["score"]) and reply["done"]
    finally:
        second.ws.send(json.dumps({"type": "close"}))
        second.close()
    assert http.get("/state", params={"episode_id": episode_id}).json()["error"]["code"] == "unknown_episode"


def test_an_episode_over_http_equals_feedback(http: httpx.Client) -> None:
    start = http.post("/reset", json={"task_id": TASK, "expert": "sim"})
    assert start.status_code == 200, start.text
    episode_id = start.json()["observation"]["episode_id"]
    missing = http.post("/step", json={"action": {"completion": WRONG}})
    assert missing.status_code == 422 and missing.json()["error"]["field"] == "episode_id"
    attempts = []
    for completion in (WRONG, RIGHT):
        attempts.append({"completion": completion})
        step = http.post("/step", json={"action": {"completion": completion}, "episode_id": episode_id})
        assert step.status_code == 200, step.text
        assert step.json()["reward"] == pytest.approx(feedback(http, attempts)["episode"]["score"])
    state = http.get("/state", params={"episode_id": episode_id}).json()
    assert state["step_count"] == 2 and state["done"] and state["attempts"] == attempts
    done = http.post("/step", json={"action": {"completion": RIGHT}, "episode_id": episode_id})
    assert done.status_code == 409 and done.json()["error"]["code"] == "episode_done"
    unknown = http.get("/state", params={"episode_id": "nope"})
    assert unknown.status_code == 404 and unknown.json()["error"]["code"] == "unknown_episode"


def test_health_schema_and_metadata_follow_openenv(http: httpx.Client) -> None:
    assert http.get("/health").json() == {"status": "healthy"}
    schema = http.get("/schema").json()
    assert set(schema) == {"action", "observation", "state"}
    assert {"completion", "action"} <= set(schema["action"]["properties"])
    meta = http.get("/metadata").json()
    assert isinstance(meta["name"], str) and isinstance(meta["description"], str)


# ---------------------------------------------------------------- limits: a server of one session
@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = start_server(tmp_path_factory.mktemp("small"), VAORA_WORKERS="1", VAORA_ENVS="phyre",
                       VAORA_MAX_SESSIONS="1", VAORA_SESSION_IDLE_S="3", VAORA_READYZ_DETAIL="1")
    yield srv
    srv.stop()


def test_the_session_limit_is_a_typed_retryable_error(small: Server) -> None:
    first, second = Socket(small), Socket(small)
    try:
        # The one slot may still hold another test's episode for VAORA_SESSION_IDLE_S (3 s): wait for it.
        deadline = time.monotonic() + 60
        while (reply := first.ask("reset", {"task_id": TASK}))["type"] != "observation":
            assert reply["data"]["code"] == "CAPACITY_REACHED" and time.monotonic() < deadline, reply
        full = second.ask("reset", {"task_id": TASK})
        assert full["data"]["code"] == "CAPACITY_REACHED" and full["data"]["retryable"]
        assert "VAORA_MAX_SESSIONS" in full["data"]["message"]
        first.ws.send(json.dumps({"type": "close"}))  # frees the slot
        deadline = time.monotonic() + 30
        while (reply := second.ask("reset", {"task_id": TASK}))["type"] != "observation":
            assert time.monotonic() < deadline, reply
        second.ws.send(json.dumps({"type": "close"}))
    finally:
        first.close()
        second.close()


def test_an_idle_episode_is_reaped(small: Server) -> None:
    idle, probe = Socket(small), Socket(small)
    try:
        deadline = time.monotonic() + 60  # another test's episode may hold the one slot for up to 3 s
        while (reply := idle.ask("reset", {"task_id": TASK}))["type"] != "observation":
            assert reply["data"]["code"] == "CAPACITY_REACHED" and time.monotonic() < deadline, reply
        assert probe.ask("reset", {"task_id": TASK})["data"]["code"] == "CAPACITY_REACHED"
        deadline = time.monotonic() + 60  # VAORA_SESSION_IDLE_S=3: the idle episode's slot frees itself
        while (reply := probe.ask("reset", {"task_id": TASK}))["type"] != "observation":
            assert reply["data"]["code"] == "CAPACITY_REACHED" and time.monotonic() < deadline
        gone = idle.ask("step", {"completion": WRONG})
        assert gone["data"]["error"]["code"] == "unknown_episode" and "VAORA_SESSION_IDLE_S" in gone["data"]["message"]
        probe.ws.send(json.dumps({"type": "close"}))
    finally:
        idle.close()
        probe.close()


def test_an_episode_survives_its_worker_dying(small: Server) -> None:
    sock = Socket(small)
    try:
        deadline = time.monotonic() + 60  # another test's episode may hold the one slot for up to 3 s
        while (reply := sock.ask("reset", {"task_id": TASK, "expert": "sim"}))["type"] != "observation":
            assert reply["data"]["code"] == "CAPACITY_REACHED" and time.monotonic() < deadline, reply
        sock.ask("step", {"completion": WRONG})
        (worker,) = httpx.get(small.url + "/readyz", timeout=10).json()["workers"]
        os.kill(worker["pid"], signal.SIGKILL)
        deadline = time.monotonic() + 120
        while (reply := sock.ask("step", {"completion": RIGHT}))["type"] != "observation":
            assert reply["data"]["retryable"] and time.monotonic() < deadline, reply  # the pool is replacing it
        with httpx.Client(base_url=small.url, timeout=60) as http:
            expected = feedback(http, [{"completion": WRONG}, {"completion": RIGHT}])
            pids = [w["pid"] for w in http.get("/readyz").json()["workers"]]
        assert worker["pid"] not in pids
        assert reply["data"]["reward"] == pytest.approx(expected["episode"]["score"]) and reply["data"]["done"]
        sock.ws.send(json.dumps({"type": "close"}))
    finally:
        sock.close()


def test_the_manifest_names_the_app_factory_and_port() -> None:
    import importlib
    from pathlib import Path

    import yaml

    from service.settings import Settings

    manifest = yaml.safe_load((Path(__file__).resolve().parents[1] / "openenv.yaml").read_text())
    assert manifest["spec_version"] == 1 and manifest["name"] == "vaora" and manifest["runtime"] == "fastapi"
    module, _, attr = manifest["app"].partition(":")
    assert callable(getattr(importlib.import_module(module), attr))
    assert manifest["port"] == Settings.model_fields["port"].default
