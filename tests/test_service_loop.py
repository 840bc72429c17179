"""The event loop never blocks: while a ~14 MB batch is read, decoded, queued and its 32 MB answer
encoded, the loop-lag probe (`vaora_event_loop_lag_seconds`) sees no stall and /healthz keeps answering.

The bound is on the server's own lag metric, not on a client's clock, and generous (0.25 s: a stall a
health check would notice; encoding this answer in one call on the loop takes ~0.35 s here)."""

from __future__ import annotations

import json
import re
import threading
from collections.abc import Iterator

import httpx
import pytest

from conftest import Server, start_server

ITEMS = 4096
STALL_S = "0.25"  # a bucket bound of the lag histogram


@pytest.fixture(scope="module")
def roomy(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server with the default body and batch limits (16 MiB, 4,096 items)."""
    srv = start_server(tmp_path_factory.mktemp("loop"))
    yield srv
    srv.stop()


def _lag(url: str) -> dict[str, float]:
    text = httpx.get(url + "/metrics", timeout=30).text
    buckets = {m[1]: float(m[2]) for m in
               re.finditer(r'^vaora_event_loop_lag_seconds_bucket\{le="([^"]+)"\} (\S+)$', text, re.M)}
    return buckets


def test_the_loop_does_not_stall_on_a_large_batch(roomy: Server) -> None:
    # the caller's outcome on every item: no rollouts, so the time goes to the body and the answer
    line = "[GREEN BALL] is at [CENTER] [128, 128] with size [20]\n"
    outcome = {"objects": [{"name": "GREEN BALL", "x": 128.0, "y": 128.0, "size": 20.0}], "p_success": 0.5}
    items = [{"outcome": outcome, "completion": f"<scene_answer>{line * 60}</scene_answer>"
                                               f"<action>[{20 + i % 200}, {40 + i // 200}, 12]</action>"}
             for i in range(ITEMS)]
    body = json.dumps({"items": items}).encode()
    assert len(body) > 14_000_000
    before = _lag(roomy.url)
    box: dict = {}

    def post() -> None:
        box["response"] = httpx.post(roomy.url + "/reward", content=body, timeout=300,
                                     headers={"content-type": "application/json"})

    thread = threading.Thread(target=post)
    thread.start()
    health = 0
    with httpx.Client(base_url=roomy.url, timeout=30) as client:
        while thread.is_alive():
            assert client.get("/healthz").status_code == 200
            health += 1
    thread.join()
    response = box["response"]
    assert response.status_code == 200, response.text[:300]
    results = response.json()["results"]
    assert len(results) == ITEMS and all("score" in r for r in results)
    after = _lag(roomy.url)
    probes = after["+Inf"] - before["+Inf"]
    stalls = probes - (after[STALL_S] - before[STALL_S])
    assert probes > 0 and health > 0  # the probe and /healthz ran while the batch was handled
    assert stalls == 0, f"{stalls:g} of {probes:g} lag probes woke more than {STALL_S} s late"
