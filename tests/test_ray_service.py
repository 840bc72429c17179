"""`vaora serve --backend ray` on a real two-node cluster (loopback): the service's own API tests.

The tests of tests/test_service_routes.py run here unchanged, against a server whose workers are Ray
actors (one per node): same answers and per-item errors, /readyz and /metrics. The pool's fault tests
run the same way in tests/test_ray_service_faults.py. Runs where Ray is installed
(`make test-integrations`).
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

pytest.importorskip("ray", reason="Ray runs in `make test-integrations` (.venv-integrations)")

from conftest import Server, start_server  # noqa: E402
from ray_testing import two_node_cluster  # noqa: E402
from test_service_routes import *  # noqa: E402,F403  (the API tests, on `server` and `http` below)

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def cluster() -> Iterator[object]:
    with two_node_cluster() as running:
        yield running


def _ray_server(cluster, folder, **settings: str) -> Server:
    return start_server(folder, VAORA_BACKEND="ray", VAORA_RAY_ADDRESS=cluster.address,
                        VAORA_READYZ_DETAIL="1", **settings)


@pytest.fixture(scope="module")
def server(cluster, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The API tests' server (2 workers, expert `sim`), its workers actors on the cluster."""
    srv = _ray_server(cluster, tmp_path_factory.mktemp("ray-server"), VAORA_MAX_BODY_BYTES="2000000")
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def http(server: Server) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=60) as client:
        yield client


def test_workers_are_actors_on_both_nodes(cluster, server: Server) -> None:
    from ray_testing import worker_processes

    body = server.readyz()
    pids = {w["pid"] for w in body["workers"]}
    actors = set(worker_processes(cluster, "ray::Worker"))
    assert len(pids) == 2 and pids <= actors, (pids, actors)
    metrics = httpx.get(server.url + "/metrics", timeout=10).text
    assert "vaora_workers_ready 2.0" in metrics
