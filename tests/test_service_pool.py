"""The worker pool under faults, over a real server: killed and hung workers, a full queue, shutdown."""

from __future__ import annotations

import asyncio
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from conftest import Server, start_server

BATCH = 256
ITEM_TIMEOUT_S = 3
_URL: list[str] = []


@pytest.fixture(scope="module")
def faulty(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server with a short item deadline, a small queue and the default expert (dqn)."""
    srv = start_server(
        tmp_path_factory.mktemp("pool"),
        VAORA_ITEM_TIMEOUT_S=str(ITEM_TIMEOUT_S),
        VAORA_QUEUE_LIMIT=str(BATCH),
        VAORA_MAX_BATCH_ITEMS=str(BATCH),
        VAORA_CHUNK_ITEMS="8",
        VAORA_LOG_LEVEL="INFO",
        VAORA_EXPERT="dqn",
        VAORA_READYZ_DETAIL="1",  # these tests find worker PIDs in /readyz
    )
    _URL[:] = [srv.url]
    yield srv
    srv.stop()


TASKS: list[str] = []


def _items(seed: int) -> list[dict]:
    """BATCH distinct actions over many tasks (no two share an outcome-cache key)."""
    if not TASKS:
        TASKS.extend(httpx.get(_URL[0] + "/tasks", timeout=30).json()["task_ids"][::10])
    return [
        {
            "task_id": TASKS[(i * 7 + seed) % len(TASKS)],
            "action": [
                0.05 + 0.9 * ((i * 37 + seed) % 101) / 100,
                0.5 + 0.4 * ((i * 11) % 7) / 7,
                0.2 + 0.001 * seed,
            ],
        }
        for i in range(BATCH)
    ]


def _post_in_thread(url: str, body: dict) -> tuple[threading.Thread, dict]:
    box: dict = {}

    def go() -> None:
        box["response"] = httpx.post(url + "/simulate", json=body, timeout=120)

    thread = threading.Thread(target=go)
    thread.start()
    return thread, box


def _busy_pid(server: Server, deadline_s: float = 10) -> int:
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        busy = [w["pid"] for w in server.readyz()["workers"] if w["busy"] and w["ready"]]
        if busy:
            return busy[0]
        time.sleep(0.01)
    raise TimeoutError("no worker became busy")


def _wait_all_ready(server: Server) -> None:
    end = time.monotonic() + 120
    while not server.readyz()["checks"]["pool"]:
        assert time.monotonic() < end, server.readyz()
        time.sleep(0.2)


def _check_against_reference(server: Server, body: dict, results: list[dict], code: str) -> None:
    assert len(results) == BATCH
    errors = [i for i, r in enumerate(results) if "error" in r]
    assert len(errors) <= 1, [results[i] for i in errors]
    assert all(results[i]["error"]["code"] == code for i in errors)
    _wait_all_ready(server)
    again = httpx.post(server.url + "/simulate", json=body, timeout=120).json()["results"]
    assert all("error" not in r for r in again)
    assert [r for i, r in enumerate(results) if i not in errors] == [
        r for i, r in enumerate(again) if i not in errors
    ]


def test_readyz_is_honest_about_the_dqn_expert(faulty: Server) -> None:
    # The repo ships the `full` checkpoint (expert/weights/full.pt), so this server must load it.
    response = httpx.get(faulty.url + "/readyz", timeout=10)
    body = response.json()
    assert body["expert"].get("dqn") == "ok", body
    assert body["checks"]["expert"] is True and body["ready"] is True and response.status_code == 200
    item = {"task_id": "00000:000", "completion": "<action>[80, 120, 12]</action>"}
    reward = httpx.post(faulty.url + "/reward", json=item, timeout=30).json()
    assert reward["expert"] == "dqn" and 0.0 <= reward["p_success"] <= 1.0


def test_other_env_without_expert_uses_sim(faulty: Server) -> None:
    level = httpx.get(faulty.url + "/tasks", params={"env": "vtools"}, timeout=30).json()["task_ids"][0]
    item = {"env": "vtools", "task_id": level, "completion": "<action>[128, 40, 10]</action>"}
    got = httpx.post(faulty.url + "/reward", json=item, timeout=30).json()
    assert got["expert"] == "sim" and got["status"] in {"SOLVED", "NOT_SOLVED", "INVALID"}
    refused = httpx.post(faulty.url + "/reward", json={**item, "expert": "dqn"}, timeout=30)
    assert refused.status_code == 422 and refused.json()["error"]["code"] == "expert_unsupported"


def test_killed_worker_fails_one_item_and_is_replaced(faulty: Server) -> None:
    body = {"items": _items(1)}
    thread, box = _post_in_thread(faulty.url, body)
    pid = _busy_pid(faulty)
    os.kill(pid, signal.SIGKILL)
    thread.join(60)
    assert box["response"].status_code == 200
    results = box["response"].json()["results"]
    _check_against_reference(faulty, body, results, "worker_crashed")
    assert pid not in {w["pid"] for w in faulty.readyz()["workers"]}
    assert 'vaora_worker_restarts_total{reason="worker_crashed"}' in httpx.get(faulty.url + "/metrics").text


def test_hung_worker_misses_its_deadline_and_is_replaced(faulty: Server) -> None:
    body = {"items": _items(2)}
    thread, box = _post_in_thread(faulty.url, body)
    pid = _busy_pid(faulty)
    os.kill(pid, signal.SIGSTOP)
    seen = _statuses_until(faulty, thread, ITEM_TIMEOUT_S + 5)
    thread.join(60)
    assert "degraded" in seen, seen  # stopped past half the item timeout: visible before it is replaced
    assert not thread.is_alive()  # answered: the stopped worker did not hold the batch (no wall-clock bound:
    # its replacement preloads for seconds on a busy machine)
    results = box["response"].json()["results"]
    errors = [r for r in results if "error" in r]
    assert [e["error"]["code"] for e in errors] in (["item_timeout"], [])
    if errors:
        assert errors[0]["error"]["status"] == 504 and "VAORA_ITEM_TIMEOUT_S" in errors[0]["error"]["message"]
    _check_against_reference(faulty, body, results, "item_timeout")


def _statuses_until(server: Server, thread: threading.Thread, seconds: float) -> set[str]:
    """The /readyz statuses seen while `thread` runs, and after it until `degraded` shows (at most
    `seconds` in all): the batch may be answered before the stopped worker is replaced, since its
    unstarted items go to the others, and the worker is stuck until then all the same."""
    seen: set[str] = set()
    end = time.monotonic() + seconds
    while (thread.is_alive() or "degraded" not in seen) and time.monotonic() < end:
        body = server.readyz()
        seen.add(body["status"])
        if body["status"] == "degraded":
            # a stuck worker, or its replacement still preloading: either way a reason says so
            stuck_or_starting = any(w["stuck"] for w in body["workers"]) or not body["checks"]["pool"]
            assert stuck_or_starting and body["reasons"]
        time.sleep(0.05)
    return seen


def test_idle_worker_killed_is_replaced(faulty: Server) -> None:
    _wait_all_ready(faulty)
    pid = faulty.readyz()["workers"][0]["pid"]
    os.kill(pid, signal.SIGKILL)
    response = httpx.post(faulty.url + "/simulate", json={"items": _items(4)}, timeout=120)
    errors = [r["error"] for r in response.json()["results"] if "error" in r]
    # Usually none: a worker that dies before acknowledging a chunk fails no item. On a loaded machine the
    # killed process may still acknowledge one chunk (seen about 1 run in 4), and then one item fails.
    assert len(errors) <= 1 and all(e["code"] == "worker_crashed" for e in errors), errors[:3]
    _wait_all_ready(faulty)
    assert pid not in {w["pid"] for w in faulty.readyz()["workers"]}


def test_healthz_answers_while_a_large_body_is_decoded(faulty: Server) -> None:
    _wait_all_ready(faulty)
    completion = "<action>[80, 120, 12]</action>" + "y" * 55_000  # 256 x 55 KB ~ 14 MB of JSON
    body = {"items": [{"task_id": "00000:000", "completion": completion, "expert": "none"}] * BATCH}
    box: dict = {}

    def post() -> None:
        box["response"] = httpx.post(faulty.url + "/reward", json=body, timeout=300)

    thread = threading.Thread(target=post)
    thread.start()
    answered = 0
    with httpx.Client(base_url=faulty.url, timeout=30) as client:
        while thread.is_alive():
            assert client.get("/healthz").status_code == 200
            answered += 1
            time.sleep(0.01)
    thread.join()
    assert box["response"].status_code == 200 and len(box["response"].json()["results"]) == BATCH
    assert answered >= 3  # the loop kept answering while the body was read, decoded and scored


def test_stopped_idle_worker_is_seen_and_replaced(faulty: Server) -> None:
    _wait_all_ready(faulty)
    pid = faulty.readyz()["workers"][0]["pid"]
    os.kill(pid, signal.SIGSTOP)  # idle: no item is sent to it, so only the pool's ping can tell
    seen: set[str] = set()
    end = time.monotonic() + 5 + ITEM_TIMEOUT_S + 20  # ping interval, then the deadline, then respawn
    while time.monotonic() < end:
        body = faulty.readyz()
        seen.add(body["status"])
        if pid not in {w["pid"] for w in body["workers"]} and body["checks"]["pool"]:
            break
        time.sleep(0.1)
    assert "degraded" in seen, seen
    assert pid not in {w["pid"] for w in faulty.readyz()["workers"]}
    assert 'vaora_worker_restarts_total{reason="unresponsive"}' in httpx.get(faulty.url + "/metrics").text
    response = httpx.post(faulty.url + "/simulate", json={"items": _items(5)}, timeout=120)
    assert all("error" not in r for r in response.json()["results"])


def test_full_queue_answers_429_with_retry_after(faulty: Server) -> None:
    _wait_all_ready(faulty)

    async def burst() -> list[httpx.Response]:
        async with httpx.AsyncClient(base_url=faulty.url, timeout=120) as client:
            return await asyncio.gather(
                *(client.post("/simulate", json={"items": _items(10 + k)}) for k in range(4))
            )

    responses = asyncio.run(burst())
    codes = sorted(r.status_code for r in responses)
    assert 200 in codes and 429 in codes, codes
    for response in responses:
        if response.status_code == 429:
            assert int(response.headers["retry-after"]) >= 1
            assert "VAORA_QUEUE_LIMIT" in response.json()["error"]["message"]
        else:
            assert len(response.json()["results"]) == BATCH


def test_graceful_shutdown_finishes_accepted_work(faulty: Server, tmp_path: Path) -> None:
    # This test stops its server, so it owns one: the module's `faulty` server keeps serving the
    # other tests whatever order they run in. `faulty` is requested only so that _items has a URL.
    own = start_server(tmp_path, VAORA_CHUNK_ITEMS="8", VAORA_LOG_LEVEL="INFO")
    try:
        _wait_all_ready(own)
        thread, box = _post_in_thread(own.url, {"items": _items(3)})
        _busy_pid(own)
        own.process.send_signal(signal.SIGTERM)
        thread.join(60)
        assert box["response"].status_code == 200
        assert all("error" not in r for r in box["response"].json()["results"])
        assert own.process.wait(60) in (0, -signal.SIGTERM)  # uvicorn re-raises the signal once drained
        assert '"stopped"' in own.log.read_text()
    finally:
        own.stop(5)
