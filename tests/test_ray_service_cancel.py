"""`vaora serve --backend ray`: a client that leaves stops its work on the actors too.

tests/test_service_cancel.py's test runs here unchanged against a server whose workers are Ray actors
on a real two-node cluster (loopback): the actors' chunks end at their next item boundary
(`ActorWorker.stop_chunk`), so their CPU time stops as a local worker's does. A module of its own, with
its own cluster: the fault tests' server holds every CPU of theirs.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

pytest.importorskip("ray", reason="Ray runs in `make test-integrations` (.venv-integrations)")

import test_service_cancel  # noqa: E402
from conftest import Server, start_server  # noqa: E402
from ray_testing import two_node_cluster  # noqa: E402
from test_service_cancel import test_a_client_that_leaves_stops_its_work  # noqa: E402,F401

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def cluster() -> Iterator[object]:
    with two_node_cluster() as running:
        yield running


@pytest.fixture(scope="module")
def leaving(cluster, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """test_service_cancel's server, its workers actors on the cluster (their PIDs in /readyz)."""
    srv = start_server(
        tmp_path_factory.mktemp("ray-cancel"),
        VAORA_BACKEND="ray",
        VAORA_RAY_ADDRESS=cluster.address,
        VAORA_READYZ_DETAIL="1",
        VAORA_LOG_LEVEL="INFO",
        VAORA_MC_K=str(test_service_cancel.MC_K),
    )
    yield srv
    srv.stop()
