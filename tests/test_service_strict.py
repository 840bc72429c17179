"""Strict inputs over a real server: unknown fields named with a suggestion, batch defaults, no coercion,
JSON-only POST bodies, bounded numbers, and the two former 500s (the connection stays usable)."""

from __future__ import annotations

import httpx
import pytest

TASK = "00000:000"
ACTION = "<action>[80, 120, 12]</action>"


def _error(response: httpx.Response) -> dict:
    assert response.headers["content-type"].startswith("application/json"), response.text[:200]
    return response.json()["error"]


@pytest.mark.parametrize(
    ("path", "body", "field", "hint"),
    [
        ("/reward", {"task_id": TASK, "completion": ACTION, "expert_splt": "cross1"}, "expert_splt",
         "expert_split"),
        ("/reward", {"items": [{"task_id": TASK, "completion": ACTION}] * 3
                     + [{"task_id": TASK, "completion": ACTION, "expert_splt": "cross1"}]},
         "items.3.expert_splt", "expert_split"),
        ("/reward", {"exprt": "sim", "items": [{"task_id": TASK, "completion": ACTION}]}, "exprt", "expert"),
        ("/reward", {"task_id": TASK, "completion": ACTION, "config": {"w_groundin": 1}}, "config.w_groundin",
         "w_grounding"),
        ("/reward", {"completion": ACTION, "outcome": {"objects": [{"name": "A", "x": 1, "y": 1, "size": 1,
                                                                    "labl": "TOP"}]}},
         "outcome.objects.0.labl", "label"),
        ("/simulate", {"task_id": TASK, "action": [0.5, 0.5, 0.5], "acton_space": "pixel"}, "acton_space",
         "action_space"),
        ("/simulate", {"expert": "dqn", "items": [{"task_id": TASK, "action": [0.5, 0.5, 0.5]}]}, "expert",
         "items"),
        ("/dqn", {"task_id": TASK, "actions": [[0.5, 0.5, 0.5]], "topk": 1}, "topk", "top_k"),
        ("/get_reward", {"query": ["x"], "labels": [TASK], "items": [{}]}, "items", "known"),
    ],
)
def test_unknown_fields_are_named_with_the_closest_known_one(
    http: httpx.Client, path: str, body: dict, field: str, hint: str
) -> None:
    response = http.post(path, json=body)
    results = response.json().get("results") if response.status_code == 200 else None
    error = results[-1]["error"] if results else _error(response)
    assert error["status"] == 422 and error["code"] == "unknown_field"
    assert error["field"] == field and hint in error["message"]


def test_unknown_query_parameters_are_refused(http: httpx.Client) -> None:
    error = _error(http.get("/tasks", params={"splt": "cross1-test"}))
    assert error["field"] == "splt" and "'split'" in error["message"]
    assert _error(http.post("/reward?debug=1", json={"task_id": TASK, "completion": ACTION}))["status"] == 422


def test_batch_defaults_apply_to_items_without_their_own(http: httpx.Client) -> None:
    body = {
        "expert": "none", "reward": "eg",
        "items": [{"task_id": TASK, "completion": ACTION}, {"task_id": TASK, "completion": ACTION,
                                                            "reward": "binary", "expert": "sim"}],
    }
    first, second = http.post("/reward", json=body).json()["results"]
    assert (first["expert"], first["reward"]) == ("none", "eg") and first["gated"] == first["p_success"] == 1.0
    assert (second["expert"], second["reward"]) == ("sim", "binary")
    bad = _error(http.post("/reward", json={**body, "reward": "best"}))
    assert bad["field"] == "reward" and "vaora-rg" in bad["message"]


@pytest.mark.parametrize(
    "action", [[True, False, True], ["0.5", "0.5", "0.5"], [0.5, 0.5, None], [1e300, 0.5, 0.5]]
)
def test_no_coercion_and_bounded_numbers(http: httpx.Client, action: list) -> None:
    error = _error(http.post("/simulate", json={"task_id": TASK, "action": action}))
    assert error["status"] == 422 and error["field"].startswith("action.")


def test_reward_preset_per_item_and_unknown_values_listed(http: httpx.Client) -> None:
    got = http.post("/reward", json={"task_id": TASK, "completion": ACTION, "expert": "none",
                                     "reward": "binary"}).json()
    assert got["reward"] == "binary" and got["score"] in (0.0, 1.0)
    error = _error(http.post("/reward", json={"task_id": TASK, "completion": ACTION, "reward": "VAORA"}))
    assert error["field"] == "reward" and all(name in error["message"] for name in ("vaora", "eg", "binary"))


def test_post_bodies_must_be_json(http: httpx.Client) -> None:
    body = b'{"task_id": "00000:000", "action": [0.5, 0.5, 0.5]}'
    for media in ("text/plain", "application/x-www-form-urlencoded", None):
        headers = {} if media is None else {"content-type": media}
        error = _error(http.post("/simulate", content=body, headers=headers))
        assert error["status"] == 415 and error["code"] == "unsupported_media_type"
    ok = http.post("/simulate", content=body, headers={"content-type": "application/json; charset=utf-8"})
    assert ok.status_code == 200


def test_former_500s_are_4xx_and_the_connection_stays_usable(http: httpx.Client) -> None:
    level = http.get("/tasks", params={"env": "vtools"}).json()["task_ids"][0]
    with httpx.Client(base_url=str(http.base_url), timeout=30) as client:  # one keep-alive connection
        error = _error(client.get(f"/tasks/vtools/{level}/prompt", params={"tool": "nope"}))
        assert error["status"] == 422 and error["field"] == "tool" and "obj1" in error["message"]
        outcome = {"objects": [{"name": "GREEN BALL", "x": 1e200, "y": 1.0, "size": 3.0}], "p_success": 0.5}
        error = _error(client.post("/reward", json={"outcome": outcome, "completion": ACTION}))
        assert error["status"] == 422 and error["field"] == "outcome.objects.0.x"
        assert client.get("/healthz").json() == {"status": "ok"}  # same connection, still answered


def test_caller_outcome_cost_is_bounded(http: httpx.Client) -> None:
    crowd = [{"name": "GRAY BAR", "x": float(i), "y": 1.0, "size": 2.0} for i in range(256)]
    error = _error(http.post("/reward", json={"outcome": {"objects": crowd}, "completion": ACTION}))
    assert error["field"] == "outcome" and "at most 64" in error["message"]  # docs/api.md: 64 of one name


def test_paper_split_names(http: httpx.Client) -> None:
    error = _error(http.get("/tasks", params={"split": "cross1"}))
    assert error["status"] == 422 and "cross1-train" in error["message"] and "cross1-test" in error["message"]
    item = {"task_id": TASK, "completion": ACTION, "expert": "dqn", "expert_split": "cross1-test"}
    response = http.post("/reward", json=item)
    assert response.status_code == 200, response.text  # the repo ships the cross1 checkpoint
    assert response.json()["expert_split"] == "cross1"


def test_limits_are_published_as_settings(http: httpx.Client) -> None:
    limits = http.get("/limits").json()
    assert limits["max_completion_chars"] >= 1_000_000 and limits["max_body_bytes"] == 2_000_000
    assert {"max_batch_items", "max_dqn_actions", "max_mc_rollouts", "reward", "mc_k", "mc_sigma"} <= set(limits)
    assert limits["reward"] == "vaora"


def test_per_item_worker_errors_carry_their_item_path(http: httpx.Client) -> None:
    items = [{"task_id": TASK, "completion": ACTION}, {"task_id": "99999:999", "completion": ACTION}]
    results = http.post("/reward", json={"items": items, "expert": "sim"}).json()["results"]
    assert "error" not in results[0] and results[1]["error"]["field"] == "items.1.task_id"


@pytest.mark.parametrize(
    ("path", "body", "field"),
    [  # docs/api.md: "`1.5` is not an integer"
        ("/dqn", {"task_id": TASK, "actions": [[0.5, 0.5, 0.5]], "top_k": 1.5}, "top_k"),
        ("/feedback", {"task_id": TASK, "attempts": [{"completion": ACTION}], "max_attempts": 1.5},
         "max_attempts"),
    ],
)
def test_a_fraction_is_not_an_integer(http: httpx.Client, path: str, body: dict, field: str) -> None:
    response = http.post(path, json=body)
    error = _error(response)
    assert response.status_code == 422 and error["field"] == field, error


@pytest.mark.parametrize("value", [1_000_000.5, -1_000_000.5, 1e300])
@pytest.mark.parametrize(
    ("make", "field"),
    [  # docs/api.md: "coordinates, sizes and actions within ±1,000,000"
        (lambda v: ("/simulate", {"task_id": TASK, "action": [v, 0.5, 0.5], "action_space": "pixel"}),
         "action.0"),
        (lambda v: ("/dqn", {"task_id": TASK, "actions": [[0.5, v, 0.5]], "action_space": "pixel"}),
         "actions.0.1"),
        (lambda v: ("/reward", {"completion": ACTION,
                                "outcome": {"objects": [{"name": "A", "x": v, "y": 1, "size": 1}]}}),
         "outcome.objects.0.x"),
    ],
)
def test_numbers_past_a_million_are_refused(http: httpx.Client, make, field: str, value: float) -> None:
    path, body = make(value)
    response = http.post(path, json=body)
    error = _error(response)
    assert response.status_code == 422 and error["field"] == field and "1000000" in error["message"], error


def test_a_million_itself_is_accepted(http: httpx.Client) -> None:
    body = {"completion": ACTION, "outcome": {"objects": [{"name": "A", "x": 1_000_000, "y": 1, "size": 1}]}}
    assert http.post("/reward", json=body).status_code == 200
