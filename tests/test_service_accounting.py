"""Every rollout is counted and priced: the experts' own rollouts in /metrics, GIFs by their frames; and
a /feedback error names the attempt it is about."""

from __future__ import annotations

import io
import re

import httpx
from PIL import Image

from service.http.edge.cost import GIF_MAX_FRAMES
from service.settings import Settings

MC_K = Settings.model_fields["mc_k"].default  # the test server runs the defaults
TASK = "00000:000"


def _counter(text: str, name: str) -> float:
    match = re.search(rf"^{name} ([0-9.e+]+)$", text, re.M)
    return float(match.group(1)) if match else 0.0


def _counts(http: httpx.Client) -> tuple[float, float]:
    text = http.get("/metrics").text
    return _counter(text, "vaora_rollouts_total"), _counter(text, "vaora_outcome_cache_hits_total")


def test_metrics_count_the_monte_carlo_experts_rollouts(http: httpx.Client) -> None:
    completion = ("<scene_answer>[GREEN BALL] is at [CENTER] [128, 128] with size [20]</scene_answer>\n"
                  "<action>[127.25, 41.5, 10]</action>")
    before, hits_before = _counts(http)
    answer = http.post("/reward", json={"task_id": TASK, "completion": completion, "expert": "mc"}).json()
    assert answer["status"] in ("SOLVED", "NOT_SOLVED")  # a valid action: the expert ran
    after, hits_after = _counts(http)
    hit = hits_after - hits_before  # the item's own rollout may come from the worker's outcome cache
    assert after - before == (1 - hit) + MC_K


def test_metrics_count_the_rollouts_of_a_monte_carlo_dqn_call(http: httpx.Client) -> None:
    actions = [[0.31, 0.72, 0.4], [0.52, 0.81, 0.3], [0.1, 0.9, 0.2]]
    before, _ = _counts(http)
    answer = http.post("/dqn", json={"task_id": TASK, "actions": actions, "expert": "mc"})
    assert answer.status_code == 200, answer.text[:300]
    after, _ = _counts(http)
    assert after - before == len(actions) * MC_K


def test_a_gif_has_no_more_frames_than_it_is_priced_for(http: httpx.Client) -> None:
    # a small ball dropped high on the left: it rolls for the whole rollout (the longest GIFs)
    for action in ("0.05,0.95,0.1", "0.5,0.95,0.2", "0.9,0.9,1.0"):
        gif = http.get("/simulate.gif", params={"task_id": TASK, "action": action})
        assert gif.status_code == 200
        assert Image.open(io.BytesIO(gif.content)).n_frames <= GIF_MAX_FRAMES


def test_a_bare_action_attempts_error_names_the_attempt(http: httpx.Client) -> None:
    miss = "<action>[30, 40, 9]</action>"
    attempts = [{"completion": miss}, {"action": [0.5, 0.5, 0.5], "action_space": "polar"}]
    single = http.post("/feedback", json={"task_id": TASK, "expert": "sim", "attempts": attempts})
    assert single.status_code == 422, single.text[:300]
    assert single.json()["error"]["field"] == "attempts.1.action_space"
    batch = http.post("/feedback", json={"expert": "sim", "items": [
        {"task_id": TASK, "attempts": [{"completion": miss}]}, {"task_id": TASK, "attempts": attempts}]})
    assert batch.status_code == 200
    assert batch.json()["results"][1]["error"]["field"] == "items.1.attempts.1.action_space"
