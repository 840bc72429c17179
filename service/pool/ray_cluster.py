"""Joining a Ray cluster: import ray only on demand, connect by address, leave cleanly.

Addresses, as `--ray` / `--ray-address` / `VAORA_RAY_ADDRESS` take them:
    "local"      start a fresh cluster on this machine (one CPU per core this process may use);
    "auto"       the cluster already running on this machine (`ray start --head`);
    "host:port"  a cluster's GCS address (run the command on one of its nodes);
    ""           Ray's own default: RAY_ADDRESS when set, else a running cluster, else a new local one.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

EXTRA_HINT = "pip install 'vaora-service[ray]'"
LOCAL_START_ATTEMPTS = 3
LOOPBACK = "127.0.0.1"
ONE_MACHINE_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"  # "0": Ray's single-machine mode (loopback only)


class RayUnavailableError(RuntimeError):
    """Ray is not installed, or the cluster cannot be reached."""


def ray_module() -> Any:
    """The `ray` package, or RayUnavailableError saying how to install it."""
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailableError(f"the Ray backend needs Ray: {EXTRA_HINT} ({exc})") from None
    return ray


def connect(address: str) -> bool:
    """Join (or start) the cluster at `address`; False when this process was connected already."""
    if address == "local" or _on_loopback(address or os.environ.get("RAY_ADDRESS", "")):
        # A cluster of this machine alone: every Ray address on loopback (Ray otherwise swaps
        # 127.0.0.1 for the machine's outward address, where a loopback cluster does not listen).
        os.environ.setdefault(ONE_MACHINE_ENV, "0")
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no usage reports sent out from our runs
    ray = ray_module()
    if ray.is_initialized():
        return False
    options: dict[str, Any] = {
        "log_to_driver": False,  # workers' output stays in the cluster's logs, not in our stdout/stderr
        "logging_level": logging.WARNING,
        "configure_logging": False,
    }
    if _on_loopback(address or os.environ.get("RAY_ADDRESS", "")):
        options["_node_ip_address"] = LOOPBACK  # join as this machine's loopback node, as the cluster is
    if address == "local":
        from service.settings import default_workers

        # Without the dashboard's extra processes.
        options.update(num_cpus=default_workers(), include_dashboard=False, _node_ip_address=LOOPBACK)
    # A new cluster's raylet dies when its dashboard agent takes more than a fixed few seconds to
    # start, which happens on a loaded machine (docs/scale.md, "Troubleshooting"): try again.
    attempts = LOCAL_START_ATTEMPTS if address == "local" else 1
    handlers = _signal_handlers()
    for attempt in range(1, attempts + 1):
        try:
            ray.init(address=address or None, **options)
            _restore(handlers)  # ray.init makes SIGTERM exit at once; the server's drain must keep it
            break
        except Exception as exc:  # Ray raises bare Exceptions for a node that fails to start
            ray.shutdown()
            if attempt == attempts:
                where = address or "default"
                raise RayUnavailableError(f"cannot join the Ray cluster at {where!r}: {exc}") from None
    return True


def _on_loopback(address: str) -> bool:
    """Whether a "host:port" cluster address is on this machine's loopback."""
    host = address.rsplit(":", 1)[0] if ":" in address else ""
    return host in ("localhost", "::1", "[::1]") or host.startswith("127.")


def _signal_handlers() -> dict[int, Any]:
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}


def _restore(handlers: dict[int, Any]) -> None:
    for sig, handler in handlers.items():
        if handler is not None:
            signal.signal(sig, handler)


def disconnect(connected: bool) -> None:
    """Leave the cluster if `connect` joined it (a cluster this process started stops with it)."""
    if connected:
        ray_module().shutdown()


def cluster_cpus() -> int:
    """CPUs of the whole cluster (at least 1)."""
    return max(1, int(ray_module().cluster_resources().get("CPU", 1)))


class RayExecutor(Executor):
    """A `concurrent.futures.Executor` whose calls are Ray tasks (one CPU each) on the cluster.

    `workers` is the cluster's CPU count when it was joined. A task whose worker dies is rerun by
    Ray (`max_retries`), so a killed node loses time, not results.
    """

    def __init__(self, address: str, max_retries: int = 3) -> None:
        self._connected = connect(address)
        self.workers = cluster_cpus()
        self._max_retries = max_retries
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        """Run `fn(*args, **kwargs)` as a Ray task; its Future resolves to the result."""
        ray = ray_module()
        if fn not in self._remote:
            self._remote[fn] = ray.remote(num_cpus=1, max_retries=self._max_retries)(fn)
        return self._remote[fn].remote(*args, **kwargs).future()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Leave the cluster (a local one this executor started stops)."""
        disconnect(self._connected)
        self._connected = False
