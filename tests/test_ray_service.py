"""`vaora serve --backend ray` on a real two-node cluster (loopback): the service's own API and fault tests.

The tests of tests/test_service_routes.py and tests/test_service_pool.py run here unchanged, against a
server whose workers are Ray actors (one per node): same answers, same per-item errors, deadlines,
restarts, /readyz and /metrics. Runs where Ray is installed (`make test-integrations`).
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

pytest.importorskip("ray", reason="Ray runs in `make test-integrations` (.venv-integrations)")

import test_service_pool  # noqa: E402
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


@pytest.fixture(scope="module")
def faulty(server: Server, cluster, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The fault tests' server (short deadline, small queue, expert dqn) on the same cluster.

    The API tests' server goes first: the cluster has a CPU for each of one server's two actors.
    """
    server.stop()
    srv = _ray_server(
        cluster,
        tmp_path_factory.mktemp("ray-pool"),
        VAORA_ITEM_TIMEOUT_S=str(test_service_pool.ITEM_TIMEOUT_S),
        VAORA_QUEUE_LIMIT=str(test_service_pool.BATCH),
        VAORA_MAX_BATCH_ITEMS=str(test_service_pool.BATCH),
        VAORA_CHUNK_ITEMS="8",
        VAORA_LOG_LEVEL="INFO",
        VAORA_EXPERT="dqn",
    )
    test_service_pool._URL[:] = [srv.url]
    yield srv
    srv.stop()


def test_workers_are_actors_on_both_nodes(cluster, server: Server) -> None:
    from ray_testing import worker_processes

    body = server.readyz()
    pids = {w["pid"] for w in body["workers"]}
    actors = set(worker_processes(cluster, "ray::Worker"))
    assert len(pids) == 2 and pids <= actors, (pids, actors)
    metrics = httpx.get(server.url + "/metrics", timeout=10).text
    assert "vaora_workers_ready 2.0" in metrics


# Last, so that they run after the API tests (their server stops the API tests' one).
from test_service_pool import *  # noqa: E402,F403  (the pool's fault tests, on `faulty` above)
