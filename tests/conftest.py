"""Shared fixtures: a real `vaora serve` on a free loopback port, started in a subprocess."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

pytest_plugins = ["browser"]  # the headless Chromium fixture for page tests

ROOT = Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 120  # spawning and preloading the workers (tasks, expert) on a busy 2-core machine
WEIGHTS = ROOT / "expert" / "weights"
# The interpreter of `vaora serve`: this one, or the main venv's when the client's tests run on another
# Python (`make test-client-py310`: the client on 3.10, the server on 3.11; the protocol clients'
# venvs of `make test-protocols`, which have no service installed).
SERVER_PYTHON = os.environ.get("VAORA_TEST_SERVER_PYTHON") or sys.executable


def shipped_split() -> str:
    """A shipped expert split to load (`full` when there), or "" when no checkpoint is shipped yet."""
    names = sorted(path.stem for path in WEIGHTS.glob("*.pt")) if WEIGHTS.is_dir() else []
    return "full" if "full" in names else (names[0] if names else "full")


TEST_SETTINGS = {  # a small, quick server; /reward defaults to the simulator's success (no weights needed)
    "VAORA_WORKERS": "2",
    "VAORA_EXPERT": "sim",
    "VAORA_EXPERT_SPLIT": shipped_split(),  # /dqn and expert "dqn" use the shipped expert when there is one
    "VAORA_LOG_LEVEL": "WARNING",
}


def free_port() -> int:
    """A TCP port free on loopback right now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass
class Server:
    """A running `vaora serve`: its base URL, process and log file."""

    url: str
    process: subprocess.Popen
    log: Path

    def readyz(self) -> dict:
        """The /readyz body."""
        return httpx.get(self.url + "/readyz", timeout=10).json()

    def wait_ready(self, timeout: float = START_TIMEOUT_S) -> dict:
        """Wait until the pool and the tasks are ready (the expert may honestly be missing)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(
                    f"server exited {self.process.returncode}:\n{self.log.read_text()[-3000:]}"
                )
            try:
                body = self.readyz()
                if body["checks"]["pool"] and body["checks"]["tasks"]:
                    return body
            except (httpx.HTTPError, ValueError, KeyError):
                pass
            time.sleep(0.2)
        raise TimeoutError(f"server not ready in {timeout} s:\n{self.log.read_text()[-3000:]}")

    def stop(self, timeout: float = 30) -> int:
        """SIGTERM (graceful), then SIGKILL after `timeout`; the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode


def start_server(log_dir: Path, **settings: str) -> Server:
    """Start `python -m service serve` with TEST_SETTINGS plus `settings` (VAORA_* names); wait."""
    port = free_port()
    log = log_dir / f"serve-{port}.log"
    env = {**os.environ, **TEST_SETTINGS, **settings, "VAORA_HOST": "127.0.0.1", "VAORA_PORT": str(port)}
    process = subprocess.Popen(
        [SERVER_PYTHON, "-m", "service", "serve"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=log.open("wb"),
    )
    server = Server(f"http://127.0.0.1:{port}", process, log)
    try:
        server.wait_ready()
    except BaseException:
        server.stop(5)
        raise
    return server


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """One shared server for the whole session (2 workers, expert `sim`, default limits)."""
    srv = start_server(tmp_path_factory.mktemp("server"), VAORA_MAX_BODY_BYTES="2000000")
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def http(server: Server) -> Iterator[httpx.Client]:
    """An httpx client on the shared server."""
    with httpx.Client(base_url=server.url, timeout=60) as client:
        yield client


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]):
    """Keep each document's snippets in file order under the random test order (pytest-randomly).

    A document's snippets are one story (a later block uses what an earlier one made, and sybil's
    `skip: next` markers are read in sequence), so tests/test_docs.py's items go back into the places
    the shuffle gave that module, in their collected order; everything else stays shuffled. This
    wrapper is registered after pytest-randomly's, so it wraps it and runs after the shuffle.
    """
    collected = {id(item): k for k, item in enumerate(items)}
    result = yield
    places = [k for k, item in enumerate(items) if item.path.name == "test_docs.py"]
    in_order = sorted((items[k] for k in places), key=lambda item: collected[id(item)])
    for k, item in zip(places, in_order, strict=True):
        items[k] = item
    return result
