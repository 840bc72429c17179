"""`vaora serve --backend ray` on a real two-node cluster (loopback): the pool's fault tests.

tests/test_service_pool.py's tests run here unchanged against a server whose workers are Ray actors.
A module of its own (and its own cluster), so that it never shares a cluster with the API tests'
server in tests/test_ray_service.py, whatever order the modules run in.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

pytest.importorskip("ray", reason="Ray runs in `make test-integrations` (.venv-integrations)")

import test_service_pool  # noqa: E402
from conftest import Server, start_server  # noqa: E402
from ray_testing import two_node_cluster  # noqa: E402
from test_service_pool import *  # noqa: E402,F403  (the pool's fault tests, on `faulty` below)

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def cluster() -> Iterator[object]:
    with two_node_cluster() as running:
        yield running


@pytest.fixture(scope="module")
def faulty(cluster, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """The fault tests' server (short deadline, small queue, expert dqn), its workers actors on the cluster."""
    srv = start_server(
        tmp_path_factory.mktemp("ray-pool"),
        VAORA_BACKEND="ray",
        VAORA_RAY_ADDRESS=cluster.address,
        VAORA_ITEM_TIMEOUT_S=str(test_service_pool.ITEM_TIMEOUT_S),
        VAORA_QUEUE_LIMIT=str(test_service_pool.BATCH),
        VAORA_MAX_BATCH_ITEMS=str(test_service_pool.BATCH),
        VAORA_CHUNK_ITEMS="8",
        VAORA_LOG_LEVEL="INFO",
        VAORA_EXPERT="dqn",
        VAORA_READYZ_DETAIL="1",  # the fault tests read the workers' PIDs from /readyz
    )
    test_service_pool._URL[:] = [srv.url]
    yield srv
    srv.stop()
