"""Cancellation over a real server: when a client leaves, its queued items are dropped, the chunks its
workers run stop after the item they are on (the workers' CPU time stops within about a second), and the
access log says 499."""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Iterator

import httpx
import pytest

from conftest import Server, start_server

MC_K = 128  # ~0.3 CPU-s per item: a 16-item chunk run to its end is ~5 CPU-s per worker
ITEMS = 60  # x (1 + MC_K) = 7,740 rollouts: under the default budget of 8,192
QUIET_WINDOW_S, QUIET_CPU_S = 0.25, 0.02  # "stopped": under 0.02 CPU-s in 0.25 s, all workers together
STOP_WITHIN_S = 1.5  # the window must start this soon after the client left (an item is ~0.3 s)
TICKS = os.sysconf("SC_CLK_TCK")
COMPLETION = ("<scene_answer>[GREEN BALL] is at [CENTER] [128, 128] with size [20]</scene_answer>\n"
              "<causal_actions_answer></causal_actions_answer>\n<placement_answer></placement_answer>\n"
              "<action>[128, 40, 10]</action>")


@pytest.fixture(scope="module")
def leaving(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server of its own that logs each request and shows worker PIDs."""
    srv = start_server(tmp_path_factory.mktemp("cancel"), VAORA_READYZ_DETAIL="1", VAORA_LOG_LEVEL="INFO",
                       VAORA_MC_K=str(MC_K))
    yield srv
    srv.stop()


def _cpu_s(pids: list[int]) -> float:
    """User + system CPU seconds of the processes (fields 14 and 15 of /proc/<pid>/stat)."""
    total = 0
    for pid in pids:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])
    return total / TICKS


def test_a_client_that_leaves_stops_its_work(leaving: Server) -> None:
    pids = [w["pid"] for w in leaving.readyz()["workers"]]
    tasks = httpx.get(leaving.url + "/tasks", params={"env": "phyre"}, timeout=10).json()["task_ids"]
    # one action on many tasks: most are valid there, so each such item runs its 1 + MC_K rollouts
    items = [{"task_id": tasks[i * 37], "expert": "mc", "completion": COMPLETION} for i in range(ITEMS)]
    body = json.dumps({"items": items}).encode()
    port = int(leaving.url.rsplit(":", 1)[1])
    sock = socket.create_connection(("127.0.0.1", port), timeout=30)
    sock.sendall(b"POST /reward HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                 b"X-Request-ID: leaving-client\r\nContent-Length: %d\r\n\r\n%s" % (len(body), body))
    end = time.monotonic() + 60
    while leaving.readyz()["queued"] == 0:  # the batch is queued and the workers are on it
        assert time.monotonic() < end
        time.sleep(0.05)
    sock.close()
    left = time.monotonic()
    # the queue empties at once (not at the workers' pace) ...
    while leaving.readyz()["queued"] > 0:
        assert time.monotonic() < left + 5, leaving.readyz()
        time.sleep(0.05)
    # ... and the running chunks stop after their current item: the workers' CPU time stops growing
    while True:
        before, start = _cpu_s(pids), time.monotonic()
        assert start < left + STOP_WITHIN_S, f"workers still busy {STOP_WITHIN_S} s after the client left"
        while time.monotonic() < start + QUIET_WINDOW_S:
            time.sleep(0.02)
        if _cpu_s(pids) - before < QUIET_CPU_S:
            break
    log_end = time.monotonic() + 10
    while True:
        lines = [line for line in leaving.log.read_text().splitlines() if "leaving-client" in line]
        if any('"status": 499' in line for line in lines):
            break
        assert time.monotonic() < log_end, lines[-3:]
        time.sleep(0.1)
