"""Cancellation over a real server: when a client leaves, its queued items are dropped, the workers'
CPU time stops growing within a few seconds, and the access log says 499."""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Iterator

import pytest

from conftest import Server, start_server

ITEMS = 480  # x (1 + VAORA_MC_K=16) = 8,160 rollouts: under the budget, ~25 CPU-s of work
TICKS = os.sysconf("SC_CLK_TCK")


@pytest.fixture(scope="module")
def leaving(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A server of its own that logs each request and shows worker PIDs."""
    srv = start_server(tmp_path_factory.mktemp("cancel"), VAORA_READYZ_DETAIL="1", VAORA_LOG_LEVEL="INFO")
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
    items = [{"task_id": f"{i % 25:05d}:000", "expert": "mc",
              "completion": f"<action>[{20 + i % 200}, {40 + i // 200 * 30}, 9]</action>"}
             for i in range(ITEMS)]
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
    # ... and the workers' CPU time stops growing: a 1 s window with under 0.1 CPU-s, within 5 s
    while True:
        before, start = _cpu_s(pids), time.monotonic()
        while time.monotonic() < start + 1:
            time.sleep(0.1)
        if _cpu_s(pids) - before < 0.1:
            break
        assert time.monotonic() < left + 5, "workers still busy 5 s after the client left"
    log_end = time.monotonic() + 10
    while True:
        lines = [line for line in leaving.log.read_text().splitlines() if "leaving-client" in line]
        if any('"status": 499' in line for line in lines):
            break
        assert time.monotonic() < log_end, lines[-3:]
        time.sleep(0.1)
