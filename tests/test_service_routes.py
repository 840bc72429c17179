"""The HTTP API over a real server: every endpoint, batches with bad items, order, determinism."""

from __future__ import annotations

import httpx
import pytest

from service.vaora import score
from sim.outcome import Outcome
from conftest import TEST_SETTINGS

TASK = "00000:000"
GOOD = (
    "<scene_reasoning>r</scene_reasoning>\n<scene_answer>\n"
    "[GREEN BALL] is at [BOTTOM] [90, 196] with size [15].\n"
    "[BLUE BALL] is at [BOTTOM-RIGHT] [192, 188] with size [31].\n</scene_answer>\n"
    "<causal_actions_reasoning>r</causal_actions_reasoning>\n<causal_actions_answer>\n"
    "[RED BALL] will PUSH the [GREEN BALL] to the RIGHT at [90, 181].\n</causal_actions_answer>\n"
    "<placement_reasoning>r</placement_reasoning>\n<placement_answer>\n"
    "[RED BALL] is located at the [TOP-LEFT] of the [GREEN BALL].\n</placement_answer>\n"
    "<action>\n[80, 120, 12]\n</action>"
)
ACTIONS = [[0.1 * i, 0.9 - 0.08 * i, 0.3] for i in range(10)]


def _sim(http: httpx.Client, body: dict) -> httpx.Response:
    return http.post("/simulate", json=body)


def test_simulate_single_and_batch_agree_in_order(http: httpx.Client) -> None:
    singles = [_sim(http, {"env": "phyre", "task_id": TASK, "action": a}).json() for a in ACTIONS]
    batch = _sim(http, {"items": [{"task_id": TASK, "action": a} for a in ACTIONS]})
    assert batch.status_code == 200
    assert batch.json()["results"] == singles
    assert {s["status"] for s in singles} <= {"SOLVED", "NOT_SOLVED", "INVALID"}
    assert all(s["status"] == s["action_status"] for s in singles)


def test_simulate_is_deterministic(http: httpx.Client) -> None:
    body = {"items": [{"task_id": f"000{t:02d}:00{t % 10}", "action": [0.5, 0.6, 0.4]} for t in range(25)]}
    assert _sim(http, body).json() == _sim(http, body).json()


def test_bad_items_fail_alone(http: httpx.Client) -> None:
    items = [
        {"task_id": TASK, "action": [0.5, 0.5, 0.5]},
        {"task_id": "99999:999", "action": [0.5, 0.5, 0.5]},
        {"env": "nope", "task_id": TASK, "action": [0.5, 0.5, 0.5]},
        {"task_id": TASK, "action": "left"},
        {"task_id": TASK, "action": [0.5, 0.5]},
        {"task_id": TASK, "action": [0.5, 0.5, 0.5], "action_space": "polar"},
        {"action": [0.5, 0.5, 0.5]},
        "not an object",
        {"task_id": TASK, "action": [0.5, 0.5, 0.5]},
    ]
    results = _sim(http, {"items": items}).json()["results"]
    assert len(results) == len(items)
    fields = [r.get("error", {}).get("field") for r in results]
    assert fields == [
        None,
        "items.1.task_id",
        "items.2.env",
        "items.3.action",
        "items.4.action",
        "items.5.action_space",
        "items.6.task_id",
        "items.7",
        None,
    ]
    assert results[0] == results[-1]
    statuses = [r.get("error", {}).get("status") for r in results]
    assert statuses == [None, 404, 404, 422, 422, 422, 422, 422, None]


@pytest.mark.parametrize(
    ("body", "status", "field"),
    [
        ({"task_id": TASK, "action": [0.5, 0.5, 0.5], "env": "nope"}, 404, "env"),
        ({"task_id": "x" * 100_000, "action": [0.5, 0.5, 0.5]}, 422, "task_id"),
        (b'{"task_id": "00000:000", "action": [1e400, 0.5, 0.5]}', 422, "action.0"),
        ({"task_id": TASK, "action": [True, {}, None]}, 422, "action.0"),
        ({"task_id": 5, "action": [0.5, 0.5, 0.5]}, 422, "task_id"),
        ({"items": "many"}, 422, "items"),
        ([1, 2, 3], 422, "body"),
    ],
)
def test_hostile_single_bodies_get_4xx_naming_the_field(
    http: httpx.Client, body: object, status: int, field: str
) -> None:
    if isinstance(body, bytes):
        response = http.post("/simulate", content=body, headers={"content-type": "application/json"})
    else:
        response = http.post("/simulate", json=body)
    assert response.status_code == status, response.text
    assert response.json()["error"]["field"] == field
    assert len(response.text) < 2000


def test_nan_and_garbage_are_400(http: httpx.Client) -> None:
    for raw in (b'{"task_id": "00000:000", "action": [NaN, 0.5, 0.5]}', b"\xff\xfe", b"{", b"[" * 100_000):
        response = http.post("/simulate", content=raw, headers={"content-type": "application/json"})
        assert response.status_code == 400, raw[:20]
        assert response.json()["error"]["field"] == "body"


def test_gif_by_post_and_get(http: httpx.Client) -> None:
    posted = http.post("/simulate", json={"task_id": TASK, "action": [0.5, 0.5, 0.5], "render": "gif"})
    got = http.get("/simulate.gif", params={"task_id": TASK, "action": "0.5,0.5,0.5"})
    for response in (posted, got):
        assert response.status_code == 200
        assert response.headers["content-type"] == "image/gif"
        assert response.content[:6] == b"GIF89a"
    assert posted.content == got.content
    assert (
        http.get("/simulate.gif", params={"task_id": TASK, "action": "up"}).json()["error"]["field"]
        == "action"
    )
    assert http.get("/simulate.gif", params={"action": "0.5,0.5,0.5"}).json()["error"]["field"] == "task_id"


def test_reward_matches_in_process_scoring(http: httpx.Client) -> None:
    outcome = _sim(http, {"task_id": TASK, "action": [80, 120, 12], "action_space": "pixel"}).json()
    for expert, p in (("sim", 1.0 if outcome["status"] == "SOLVED" else 0.0), ("none", 1.0)):
        got = http.post("/reward", json={"task_id": TASK, "completion": GOOD, "expert": expert}).json()
        want = score(GOOD, Outcome.from_dict(outcome), p).to_dict()
        assert {k: got[k] for k in want} == want
        assert got["expert"] == expert and got["status"] == outcome["status"]
    assert got["grounding"] > 0


def test_reward_against_callers_outcome(http: httpx.Client) -> None:
    outcome = _sim(http, {"task_id": TASK, "action": [80, 120, 12], "action_space": "pixel"}).json()
    outcome["p_success"] = 0.5
    got = http.post("/reward", json={"outcome": outcome, "completion": GOOD}).json()
    want = score(GOOD, Outcome.from_dict(outcome), 0.5).to_dict()
    assert {k: got[k] for k in want} == want
    assert got["expert"] == "outcome"
    bad = http.post("/reward", json={"outcome": {"objects": [{"name": "X", "x": "far"}]}, "completion": ""})
    assert bad.status_code == 422 and bad.json()["error"]["field"].startswith("outcome.objects.0")


def test_reward_batch_with_bad_items(http: httpx.Client) -> None:
    items = [
        {"task_id": TASK, "completion": GOOD, "expert": "none"},
        {"task_id": TASK, "completion": "x" * 1_000_001},
        {"task_id": TASK, "completion": GOOD, "expert": "oracle"},
        {"task_id": TASK, "completion": GOOD, "config": {"w_grounding": -1}},
        {"task_id": TASK, "completion": GOOD, "config": {"w_grounding": 0.4}, "expert": "none"},
        {"completion": GOOD},
        {"task_id": TASK, "completion": "<action>[999, 1, 1]</action> \x00 \u2603", "expert": "none"},
        {"task_id": TASK, "completion": GOOD, "expert": "none"},
    ]
    results = http.post("/reward", json={"items": items}).json()["results"]
    assert [r.get("error", {}).get("field") for r in results] == [
        None,
        "items.1.completion",
        "items.2.expert",
        "items.3.config.w_grounding",
        None,
        "items.5",
        None,
        None,
    ]
    assert "1000000" in results[1]["error"]["message"]
    assert results[0] == results[-1]
    assert results[4]["grounding"] == pytest.approx(2 * results[0]["grounding"])
    assert results[6]["gated"] == 0.0 and results[6]["p_success"] == 0.0


def test_dqn_is_honest_about_the_expert(http: httpx.Client, server) -> None:
    body = {"task_id": TASK, "actions": [[0.5, 0.5, 0.5], [0.2, 0.9, 0.1], [0.8, 0.7, 0.3]], "top_k": 2}
    response = http.post("/dqn", json=body)
    assert server.readyz()["expert"].get("dqn") == "ok"  # the repo ships the checkpoint: it must load
    assert response.status_code == 200, response.text
    data = response.json()
    assert len(data["p_success"]) == 3 and all(0 <= p <= 1 for p in data["p_success"])
    assert [t["p_success"] for t in data["top_k"]] == sorted(data["p_success"], reverse=True)[:2]
    assert http.post("/dqn", json=body).json() == data
    pixel = {"task_id": TASK, "actions": [[80, 120, 12], [128, 40, 10]], "action_space": "pixel"}
    p = http.post("/dqn", json=pixel).json()["p_success"]
    rewards = http.post(
        "/reward",
        json={
            "items": [
                {"task_id": TASK, "completion": f"<action>{a}</action>", "expert": "dqn"}
                for a in pixel["actions"]
            ]
        },
    ).json()["results"]
    assert [r["p_success"] for r in rewards] == [
        q if r["status"] != "INVALID" else 0.0 for q, r in zip(p, rewards, strict=True)
    ]
    assert http.post("/dqn", json={**body, "task_id": "nope"}).status_code == 404
    assert http.post("/dqn", json={**body, "actions": [[0.5, 0.5]]}).json()["error"]["field"] == "actions.0"


def test_tasks(http: httpx.Client) -> None:
    listing = http.get("/tasks", params={"env": "phyre"}).json()
    assert listing["count"] == 2500 and listing["task_ids"][0] == TASK
    split = http.get("/tasks", params={"env": "phyre", "split": "cross1-test"}).json()
    assert 0 < split["count"] < 2500 and split["split"] in listing["splits"]
    assert http.get("/tasks", params={"split": "bogus"}).json()["error"]["field"] == "split"
    assert http.get("/tasks", params={"env": "bogus"}).status_code == 404
    task = http.get(f"/tasks/phyre/{TASK}").json()
    assert task["description"] and task["goal"]["object1"] == "GREEN BALL"
    assert {o["name"] for o in task["objects"]} >= {"GREEN BALL", "BLUE BALL"}
    image = http.get(task["image"])
    assert image.headers["content-type"] == "image/png" and image.content[:4] == b"\x89PNG"
    prompt = http.get(task["prompt"]).json()
    assert "<image>" in prompt["prompt"] and prompt["image_url"] == task["image"]
    assert http.get("/tasks/phyre/99999:999").status_code == 404
    assert http.get("/tasks/phyre/99999:999/image.png").json()["error"]["field"] == "task_id"


def test_get_reward_openrlhf_shape(http: httpx.Client) -> None:
    prompt = "PROMPT "
    body = {
        "query": [prompt + GOOD, prompt + GOOD, "junk"],
        "prompts": [prompt, prompt, "x"],
        "labels": [TASK, f"phyre/{TASK}", "99999:999"],
    }
    data = http.post("/get_reward", json=body).json()
    assert len(data["rewards"]) == 3 and data["rewards"] == data["scores"]
    assert data["rewards"][0] == data["rewards"][1]
    assert data["errors"][:2] == [None, None] and data["errors"][2]["field"] == "labels.2.task_id"
    assert data["rewards"][2] == 0.0 and data["extra_logs"]["gated"][2] is None
    mismatch = http.post("/get_reward", json={"query": ["a"], "labels": []})
    assert mismatch.status_code == 422 and mismatch.json()["error"]["field"] == "labels"


def test_request_id_is_echoed_or_made(http: httpx.Client) -> None:
    assert http.get("/healthz", headers={"X-Request-ID": "abc-123:4"}).headers["x-request-id"] == "abc-123:4"
    made = http.get("/healthz", headers={"X-Request-ID": "bad id\twith spaces"}).headers["x-request-id"]
    assert len(made) == 32


def test_health_ready_metrics_docs(http: httpx.Client) -> None:
    assert http.get("/healthz").json() == {"status": "ok"}
    ready = http.get("/readyz")
    body = ready.json()
    assert body["checks"]["pool"] and body["checks"]["tasks"]
    assert ready.status_code == (200 if body["ready"] else 503)
    text = http.get("/metrics").text
    for name in (
        "vaora_requests_total",
        "vaora_request_seconds_bucket",
        "vaora_queue_depth",
        "vaora_rollouts_total",
        "vaora_worker_restarts_total",
        "vaora_items_total",
    ):
        assert name in text
    spec = http.get("/openapi.json").json()
    assert {
        "/simulate",
        "/simulate.gif",
        "/reward",
        "/dqn",
        "/tasks",
        "/tasks/{env}/{task_id}",
        "/tasks/{env}/{task_id}/image.png",
        "/tasks/{env}/{task_id}/prompt",
        "/get_reward",
        "/healthz",
        "/readyz",
        "/metrics",
    } <= set(spec["paths"])
    assert "examples" in spec["paths"]["/reward"]["post"]["requestBody"]["content"]["application/json"]
    assert http.get("/docs").status_code == 200


def test_limits_name_the_limit(http: httpx.Client) -> None:
    big = b'{"task_id": "00000:000", "completion": "' + b"a" * 3_000_000 + b'"}'
    response = http.post("/reward", content=big, headers={"content-type": "application/json"})
    assert response.status_code == 413 and "VAORA_MAX_BODY_BYTES" in response.json()["error"]["message"]
    many = {"items": [{"task_id": TASK, "action": [0.5, 0.5, 0.5]}] * 4097}
    response = http.post("/simulate", json=many)
    assert response.status_code == 413 and "VAORA_MAX_BATCH_ITEMS" in response.json()["error"]["message"]
    assert http.get("/nowhere").status_code == 404
    assert http.delete("/reward").status_code == 405


def _metric(text: str, name: str) -> float:
    """The value of an unlabelled metric in the Prometheus exposition text (0 before its first count)."""
    for line in text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return 0.0


def test_a_repeated_action_is_served_from_the_outcome_cache_and_counted(http: httpx.Client) -> None:
    """A re-sent action is the cached outcome, counted as a hit and not as a rollout (docs/api.md "Outcome cache").

    Each worker caches what it simulated; a request goes to either worker, so of the repeats at most one
    per other worker is simulated again. Identical items of one batch share one run before any worker
    sees them, so the repeats are separate requests. The action is one no other test sends.
    """
    workers = int(TEST_SETTINGS["VAORA_WORKERS"])
    item = {"task_id": "00001:003", "action": [0.3141, 0.2718, 0.1618]}

    def counts() -> tuple[float, float]:
        text = http.get("/metrics").text
        return _metric(text, "vaora_rollouts_total"), _metric(text, "vaora_outcome_cache_hits_total")

    rollouts0, hits0 = counts()
    first = _sim(http, {"items": [item] * 4}).json()["results"]
    rollouts1, hits1 = counts()
    assert first == [first[0]] * 4 and first[0]["status"] in ("SOLVED", "NOT_SOLVED")
    assert (rollouts1 - rollouts0, hits1 - hits0) == (1, 0)  # one run for the batch's four copies
    repeats = 4
    assert all(_sim(http, item).json() == first[0] for _ in range(repeats))
    rollouts2, hits2 = counts()
    assert rollouts2 - rollouts1 <= workers - 1 and hits2 - hits1 >= repeats - (workers - 1)
    assert (rollouts2 - rollouts1) + (hits2 - hits1) == repeats
