"""Fair and bounded cost over a real server: a small request is not starved by a large one, and an item
at every limit of a caller's outcome is still answered."""

from __future__ import annotations

import threading
import time

import httpx

from conftest import Server

TASK = "00000:000"
LARGE = 2000  # items of the large request: seconds of work for two workers


def test_a_small_request_is_served_between_the_chunks_of_a_large_one(server: Server) -> None:
    large = {"items": [{"task_id": TASK, "action": [0.05 + 0.9 * i / LARGE, 0.8, 0.3]} for i in range(LARGE)]}
    finished: list[str] = []  # the order the two answers arrived in (list.append is atomic)
    box: dict[str, httpx.Response] = {}

    def post_large() -> None:
        box["large"] = httpx.post(server.url + "/simulate", json=large, timeout=300)
        finished.append("large")

    thread = threading.Thread(target=post_large)
    thread.start()
    end = time.monotonic() + 60
    while server.readyz()["queued"] == 0:  # the large batch is queued behind busy workers
        assert time.monotonic() < end and thread.is_alive()
        time.sleep(0.01)
    small = httpx.post(server.url + "/simulate", json={"task_id": TASK, "action": [0.5, 0.5, 0.5]}, timeout=300)
    finished.append("small")
    queued_after_small = server.readyz()["queued"]
    thread.join(300)
    assert small.status_code == 200 and box["large"].status_code == 200
    assert finished == ["small", "large"] and queued_after_small > 0  # not first-in, first-out
    results = box["large"].json()["results"]
    assert len(results) == LARGE and all("error" not in r for r in results)


def test_an_item_at_the_outcome_limits_is_answered(http: httpx.Client) -> None:
    cap = http.get("/limits").json()["max_objects_per_name"]
    crowd = [{"name": "GRAY BAR", "x": float(i), "y": 10.0, "size": 5.0} for i in range(cap)]  # at the cap
    lines = "[GRAY BAR] is at [TOP] [10, 10] with size [5].\n" * 400
    completion = f"<scene_answer>\n{lines}</scene_answer>\n<action>[10, 10, 5]</action>"
    response = http.post("/reward", json={"outcome": {"objects": crowd, "p_success": 0.5},
                                          "completion": completion})
    assert response.status_code == 200, response.text[:300]
    assert 0.0 <= response.json()["score"] <= 4.0


def test_an_official_tasks_outcome_posts_back_to_reward(http: httpx.Client) -> None:
    # 00013:015 is PHYRE's most crowded official scene: 45 BLACK BALLs (counted in the answer itself)
    outcome = http.post("/simulate", json={"task_id": "00013:015", "action": [0.5, 0.5, 0.5]})
    assert outcome.status_code == 200, outcome.text[:300]
    names = [obj["name"] for obj in outcome.json()["objects"]]
    assert max(names.count(name) for name in set(names)) >= 45
    response = http.post("/reward", json={"outcome": outcome.json(),
                                          "completion": "<action>[0.5, 0.5, 0.5]</action>"})
    assert response.status_code == 200, response.text[:300]
