"""The edge's guards over real HTTP (uvicorn on loopback, the real app): bearer auth, Host allow-list,
header and body deadlines (slow clients), and a genuine bug answering JSON 500 on a usable connection."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
import uvicorn
from conftest import free_port

from service.http.app import create_app
from service.http.protocol import protocol_with_deadline
from service.settings import Settings

KEYS = ("first-key", "second-key")
DEADLINE_S = 1.0
BUDGET = 100  # rollouts per request: a PNG (1) fits, a GIF (1 + a rollout's worth per frame) does not


@pytest.fixture(scope="module")
def guarded() -> Iterator[str]:
    """The app with two API keys, an allow-list and 1 s deadlines, plus a route that has a bug."""
    settings = Settings(
        workers=1, envs="phyre", expert="sim", expert_split="full", api_key=",".join(KEYS),
        allowed_hosts="127.0.0.1", body_timeout_s=DEADLINE_S, graceful_timeout_s=1, log_level="WARNING",
        max_rollouts_per_request=BUDGET,
    )
    app = create_app(settings)

    async def buggy() -> dict:
        raise RuntimeError("a genuine bug")

    app.add_api_route("/buggy", buggy, methods=["GET"])
    port = free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                            http=protocol_with_deadline(DEADLINE_S), timeout_graceful_shutdown=1)
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            if httpx.get(url + "/healthz", timeout=2).status_code == 200:
                break
        except httpx.HTTPError:
            time.sleep(0.1)
    yield url
    server.should_exit = True
    thread.join(30)


def _auth(key: str) -> dict[str, str]:
    return {"authorization": f"Bearer {key}"}


def test_bearer_auth_with_any_of_the_keys(guarded: str) -> None:
    body = {"task_id": 5, "action": [0.5, 0.5, 0.5]}  # refused at the edge: no worker needed
    for headers in ({}, _auth("wrong"), {"authorization": "Basic Zmlyc3Qta2V5"}, {"authorization": "Bearer"}):
        response = httpx.post(guarded + "/simulate", json=body, headers=headers)
        assert response.status_code == 401 and response.json()["error"]["code"] == "unauthorized"
        assert response.headers["www-authenticate"] == "Bearer"
    for key in KEYS:
        response = httpx.post(guarded + "/simulate", json=body, headers=_auth(key))
        assert response.status_code == 422 and response.json()["error"]["field"] == "task_id"
    assert httpx.get(guarded + "/healthz").status_code == 200  # health stays open
    assert httpx.get(guarded + "/docs").status_code == 200


def test_pictures_are_behind_the_key_and_priced_by_frames(guarded: str) -> None:
    gif, png = "/simulate.gif?task_id=00000:000&action=0.5,0.5,0.5", "/tasks/phyre/00000:000/image.png"
    for path in (gif, png):  # any web page could embed these: with a key set they need it
        assert httpx.get(guarded + path).status_code == 401
    refused = httpx.get(guarded + gif, headers=_auth(KEYS[0]), timeout=60)
    assert refused.status_code == 413, refused.text[:300]
    assert "VAORA_MAX_ROLLOUTS_PER_REQUEST" in refused.json()["error"]["message"]
    posted = httpx.post(guarded + "/simulate", headers=_auth(KEYS[0]), timeout=60,
                        json={"task_id": "00000:000", "action": [0.5, 0.5, 0.5], "render": "gif"})
    assert posted.status_code == 413 and posted.json()["error"]["code"] == "limit_exceeded"
    image = httpx.get(guarded + png, headers=_auth(KEYS[0]), timeout=60)
    assert image.status_code == 200 and image.content[:4] == b"\x89PNG"


def test_hosts_outside_the_allow_list_are_refused(guarded: str) -> None:
    response = httpx.get(guarded + "/healthz", headers={"host": "attacker.example"})
    assert response.status_code == 400 and response.json()["error"]["code"] == "invalid_host"


def test_a_genuine_bug_is_a_json_500_and_the_connection_stays_usable(guarded: str) -> None:
    with httpx.Client(base_url=guarded, headers=_auth(KEYS[0])) as client:
        response = client.get("/buggy")
        assert response.status_code == 500 and response.json()["error"]["code"] == "internal"
        assert response.headers.get("connection") != "close"
        assert client.get("/healthz").json() == {"status": "ok"}  # same connection


def _closed_within(sock: socket.socket, seconds: float) -> bytes:
    """What the server sent before closing the connection (waits at most `seconds`)."""
    sock.settimeout(seconds)
    data = b""
    try:
        while chunk := sock.recv(4096):
            data += chunk
    except TimeoutError:
        pytest.fail(f"connection still open after {seconds} s; got {data[:200]!r}")
    return data


def test_slow_headers_are_dropped(guarded: str) -> None:
    port = int(guarded.rsplit(":", 1)[1])
    with socket.create_connection(("127.0.0.1", port)) as sock:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # never finishes its headers
        assert _closed_within(sock, 10 * DEADLINE_S + 10) == b""


def test_slow_bodies_get_408(guarded: str) -> None:
    port = int(guarded.rsplit(":", 1)[1])
    with socket.create_connection(("127.0.0.1", port)) as sock:
        sock.sendall(b"POST /simulate HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                     b"Authorization: Bearer first-key\r\nContent-Length: 100\r\n\r\n{\"task")
        answer = _closed_within(sock, 10 * DEADLINE_S + 10)
    assert answer.startswith(b"HTTP/1.1 408") and b"body_timeout" in answer
