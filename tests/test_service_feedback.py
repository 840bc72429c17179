"""`POST /feedback` over a real server: the latest attempt's feedback, its reward, the episode's reward."""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import httpx
import pytest
from PIL import Image

import sim
from sim.narration import feedback

TASK = "00000:000"
PAPER = (Path(__file__).parent / "data" / "paper_traces" / "phyre.txt").read_text()
MISS = PAPER.replace("[51, 39, 23]", "[80, 120, 12]")  # the paper's reasoning with another action


def test_one_attempt_equals_reward_and_describes_the_rollout(http: httpx.Client) -> None:
    for preset in ("vaora", "eg", "binary"):
        body = {"task_id": TASK, "expert": "sim", "reward": preset, "attempts": [{"completion": MISS}]}
        got = http.post("/feedback", json=body)
        assert got.status_code == 200, got.text
        fb = got.json()
        want = http.post("/reward", json={"task_id": TASK, "expert": "sim", "reward": preset,
                                          "completion": MISS}).json()
        assert fb["reward"] == want  # the turn's breakdown is /reward's
        assert (fb["episode"]["gated"], fb["episode"]["grounding"]) == (want["gated"], want["grounding"])
    assert fb["turn"] == 1 and fb["status"] == want["status"]
    assert fb["text"] == feedback(sim.get("phyre").replay(TASK, [80, 120, 12], "pixel")).text
    assert [f["name"] for f in fb["frames"]] == ["first_collision", "chain", "final"]
    assert Image.open(io.BytesIO(base64.b64decode(fb["frames"][0]["png"]))).size == (256, 256)


def test_the_latest_of_several_attempts_is_fed_back(http: httpx.Client) -> None:
    attempts = [{"action": [30, 30, 5], "action_space": "pixel"}, {"completion": MISS}]
    fb = http.post("/feedback", json={"task_id": TASK, "expert": "sim", "attempts": attempts,
                                      "frames": False}).json()
    assert fb["turn"] == 2 and fb["frames"] == [] and fb["text"].startswith("You placed the [RED BALL] at [80, 120]")
    assert fb["episode"] is None  # a bare action has no reasoning to score: no episode reward


def test_a_discounted_episode_is_the_formula_over_the_attempts_rewards(http: httpx.Client) -> None:
    # On the paper's own task its action solves and MISS does not: a miss, then the solution, then a
    # miss that no longer counts. With the simulator's gate (p = 1 on a solve) the episode pays
    # discount**1 * 1 * (1 + mean r_P + mean r_C) over the two scored attempts, and mean r_G.
    task = "00006:166"
    attempts = [{"completion": MISS}, {"completion": PAPER}, {"completion": MISS}]
    fb = http.post("/feedback", json={"task_id": task, "expert": "sim", "attempts": attempts,
                                      "discount": 0.5}).json()
    turns = [http.post("/reward", json={"task_id": task, "expert": "sim", "completion": a["completion"]}).json()
             for a in attempts[:2]]
    assert [t["success"] for t in turns] == [False, True]
    episode = fb["episode"]
    assert episode["ended_at"] == 1 and episode["turns_scored"] == 2 and episode["solved"] is True
    mean = {k: (turns[0][k] + turns[1][k]) / 2 for k in ("placement", "collision", "grounding")}
    assert episode["gated"] == pytest.approx(0.5 * 1.0 * (1 + mean["placement"] + mean["collision"]))
    assert episode["grounding"] == pytest.approx(mean["grounding"])


def test_bare_action_attempt_and_invalid_action(http: httpx.Client) -> None:
    fb = http.post("/feedback", json={"task_id": TASK, "attempts": [
        {"action": [0.5, 0.5, 0.5]}]}).json()
    assert fb["reward"] is None and fb["outcome"]["task_id"] == TASK
    bad = http.post("/feedback", json={"task_id": TASK, "attempts": [{"completion": "<action>[x]</action>"}]})
    assert bad.status_code == 200 and "could not be used" in bad.json()["text"] and bad.json()["outcome"] is None


@pytest.mark.parametrize("body, field", [
    ({"task_id": TASK, "attempts": []}, "attempts"),
    ({"task_id": TASK, "attempts": [{"completion": "x", "action": [1, 2, 3]}]}, "attempts.0"),
    ({"task_id": TASK, "attempts": [{"completion": "x"}], "discount": 0}, "discount"),
    ({"task_id": TASK, "attempts": [{"completon": "x"}]}, "attempts.0.completon"),
    ({"task_id": TASK, "attempts": [{"completion": "x"}] * 17}, "attempts"),
])
def test_bad_episodes_are_422_naming_the_field(http: httpx.Client, body: dict, field: str) -> None:
    r = http.post("/feedback", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["error"]["field"] == field


def test_batch_keeps_order_and_isolates_a_bad_item(http: httpx.Client) -> None:
    items = [{"task_id": TASK, "attempts": [{"completion": MISS}]},
             {"task_id": "99999:999", "attempts": [{"completion": MISS}]},
             {"task_id": TASK, "attempts": [{"action": [30, 30, 5], "action_space": "pixel"}]}]
    r = http.post("/feedback", json={"items": items, "expert": "sim"})
    assert r.status_code == 200
    results = r.json()["results"]
    assert results[0]["turn"] == 1 and results[1]["error"]["field"].startswith("items.1")
    assert results[2]["text"].startswith("You placed the [RED BALL] at [30, 30]")
    assert json.dumps(results[0]) == json.dumps(http.post("/feedback", json={**items[0], "expert": "sim"}).json())


def test_the_client_feedback_call_matches_the_raw_api(server) -> None:
    from vaora_client import Client

    attempts = [{"action": [30, 30, 5], "action_space": "pixel"}, {"completion": MISS}]
    raw = httpx.post(server.url + "/feedback", json={"task_id": TASK, "expert": "sim", "attempts": attempts},
                     timeout=60).json()
    with Client(server.url) as client:
        got = client.feedback("phyre", TASK, attempts, expert="sim")
    assert got.text == raw["text"] and got.turn == 2 and got.status == raw["status"]
    assert got.reward is not None and got.reward.score == raw["reward"]["score"] and got.episode is None
