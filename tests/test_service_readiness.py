"""Readiness over a real server: a replica that lost one worker stays in rotation (200, `degraded`), and
without a key `/readyz` shows status, not worker PIDs or error text."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator

import httpx
import pytest

from conftest import Server, start_server


@pytest.fixture(scope="module")
def detailed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server of its own (this module kills its workers) that shows worker PIDs."""
    srv = start_server(tmp_path_factory.mktemp("ready"), VAORA_READYZ_DETAIL="1")
    yield srv
    srv.stop()


def test_readyz_stays_200_and_degraded_while_one_worker_respawns(detailed: Server) -> None:
    body = detailed.readyz()
    assert body["status"] == "ok" and len(body["workers"]) == 2
    pid = body["workers"][0]["pid"]
    os.kill(pid, signal.SIGKILL)
    seen: list[tuple[int, str]] = []
    end = time.monotonic() + 120
    with httpx.Client(base_url=detailed.url, timeout=10) as client:
        while True:
            response = client.get("/readyz")
            body = response.json()
            seen.append((response.status_code, body["status"]))
            if body["status"] == "degraded":
                assert response.status_code == 200 and body["ready"] and body["checks"]["serving"]
                assert not body["checks"]["pool"] and any("respawning" in r for r in body["reasons"])
            respawned = pid not in {w["pid"] for w in body["workers"]}
            if respawned and body["status"] == "ok":
                break
            assert time.monotonic() < end, seen[-5:]
            time.sleep(0.02)
    assert ("200", "degraded") in {(str(c), s) for c, s in seen}, seen[:5]  # the respawn was seen
    assert all(code == 200 for code, _ in seen), seen  # never pulled from rotation


def test_readyz_without_a_key_shows_no_pids_or_error_text(http: httpx.Client) -> None:
    body = http.get("/readyz").json()
    assert body["workers"] and all(w["pid"] is None and w["last_error"] is None for w in body["workers"])
    assert body["status"] in ("ok", "degraded")
