"""The worker pool on a Ray cluster: the same `WorkerPool`, its workers Ray actors instead of processes.

Only the transport changes. `WorkerPool` keeps the queue, the per-item deadlines, the chunking, the
error values, the restarts and the stats; `RayPool` hands it a launcher whose "process" is an actor
(one CPU, spread over the cluster's nodes) and whose "connection" is the actor's streaming generator:
the actor yields one result per item (`service.pool.worker.answers`, as the local worker does), so the pool
sees each item's receipt as it lands, and a killed or hung actor fails only the item it was running
while the rest of its chunk goes back to the queue and a new actor takes the slot.

Ray is imported only here and in `service.pool.ray_cluster`, and only when a Ray backend is asked for.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from typing import Any

from service.pool.pool import WorkerArgs, WorkerPool
from service.pool.ray_cluster import cluster_cpus, connect, disconnect, ray_module
from service.pool.state import PoolConfig
from service.pool.worker import PING

_ACTOR_CLASS: list[Any] = []


def _actor_class() -> Any:
    """The actor class, made once per process (ray is imported only when a Ray pool is built)."""
    if _ACTOR_CLASS:
        return _ACTOR_CLASS[0]
    ray = ray_module()

    class Worker:
        """One worker on the cluster: preload, then stream one answer per item of each chunk."""

        def __init__(self, work: WorkerArgs) -> None:
            self.work = work
            self.forever = threading.Event()
            self.stop_at = 0  # chunks up to this number end at their next item boundary

        def preload(self) -> tuple[str, Any]:
            """Run the initializer: ("ready", info with pid and node) or ("failed", why)."""
            from service.pool.worker import preload

            kind, info = preload(self.work[2], self.work[3])
            if kind == "ready":
                info = {**info, "node": ray.util.get_node_ip_address()}
            return kind, info

        def run(self, chunk: list[Any], number: int) -> Any:
            """Yield one result per item of chunk `number` (from 1), in order, until `stop` ends it."""
            from service.pool.worker import answers

            fn, error_value, _, _, prepare = self.work
            yield from answers(chunk, fn, error_value, prepare, lambda: self.stop_at >= number)

        @ray.method(concurrency_group="control")
        def stop(self, number: int) -> None:
            """End chunk `number` at its next item boundary (runs beside `run`, in its own thread)."""
            self.stop_at = max(self.stop_at, number)

        def ping(self) -> str:
            """The idle check: answers as a worker process answers the pool's PING."""
            from service.pool.worker import PONG

            return PONG

        @ray.method(concurrency_group="life")
        def lifeline(self) -> None:
            """Never returns: its reference fails exactly when the actor dies (a cheap liveness check)."""
            self.forever.wait()

    _ACTOR_CLASS.append(
        ray.remote(
            num_cpus=1,
            max_restarts=0,  # the pool replaces a dead actor itself, as it respawns a dead process
            max_task_retries=0,  # a crashed item is failed, not rerun: a poison item must not loop
            concurrency_groups={"life": 1, "control": 1},
        )(Worker)
    )
    return _ACTOR_CLASS[0]


class ActorWorker:
    """An actor seen as the pool sees a worker: both its process and its connection.

    As a process: `pid` (the actor's, once it said ready), `is_alive()`, `kill()`, `join(timeout)`,
    `exitcode` (always None: Ray does not report one). As a connection: `send(chunk)` starts the chunk,
    `poll(timeout)` waits for the next receipt, `recv()` takes it; each raises EOFError once the actor
    is gone, as a pipe to a dead process does. `stop_chunk(n)` ends the nth chunk sent at its next item
    boundary (the actor then answers STOPPED), as `service.pool.process.PipeEnd` does for a process.
    """

    def __init__(self, index: int, work: WorkerArgs) -> None:
        ray = ray_module()
        self._ray = ray
        self.name = f"vaora-worker-{index}"
        self.actor = _actor_class().options(scheduling_strategy="SPREAD").remote(work)
        self._lifeline = self.actor.lifeline.remote()
        self._pending: Any = self.actor.preload.remote()  # an ObjectRef, then a chunk's generator
        self.pid: int | None = None
        self.exitcode: int | None = None
        self._chunks = 0  # chunks sent, counted as the pool's slot counts them

    # ------------------------------------------------------------------ process side
    def is_alive(self) -> bool:
        """False once the actor has died or was killed."""
        done, _ = self._ray.wait([self._lifeline], timeout=0)
        return not done

    def kill(self) -> None:
        """Stop the actor at once (its running item is lost, as with SIGKILL)."""
        try:
            self._ray.kill(self.actor, no_restart=True)
        except Exception:  # already gone, or the cluster is: nothing left to stop
            pass

    def join(self, timeout: float | None = None) -> None:
        """Wait up to `timeout` s for the actor to be gone."""
        self._ray.wait([self._lifeline], timeout=timeout)

    # --------------------------------------------------------------- connection side
    def send(self, chunk: list[Any] | None) -> None:
        """Start a chunk on the actor (None: the pool is done with it, so it is stopped)."""
        if chunk is None:
            self.kill()
            return
        if not self.is_alive():
            raise EOFError(f"{self.name} is gone")
        if chunk == PING:
            self._pending = self.actor.ping.remote()
            return
        self._pending = self.actor.run.remote(chunk, self._chunks + 1)
        self._chunks += 1

    def stop_chunk(self, number: int) -> None:
        """End chunk `number` at its next item boundary (a message to the actor; a dead one is ignored)."""
        try:
            self.actor.stop.remote(number)
        except Exception:  # the actor or the cluster is gone: nothing is running to stop
            pass

    def poll(self, timeout: float | None = None) -> bool:
        """Whether the next answer (the ready signal, then one per item) is there within `timeout` s."""
        if self._pending is None:
            return False
        ready, _ = self._ray.wait([self._pending], timeout=timeout)
        return bool(ready)

    def recv(self) -> Any:
        """The next answer; EOFError when the actor died before giving it."""
        pending = self._pending
        try:
            if isinstance(pending, self._ray.ObjectRefGenerator):
                return self._ray.get(next(pending))
            self._pending = None
            message = self._ray.get(pending)
            if message[0] == "ready":
                self.pid = message[1].get("pid")
            return message
        except (StopIteration, self._ray.exceptions.RayError) as exc:
            raise EOFError(f"{self.name} is gone: {type(exc).__name__}") from None

    def close(self) -> None:
        """Drop the running chunk's stream."""
        self._pending = None


def _launch_actor(index: int, work: WorkerArgs) -> tuple[ActorWorker, ActorWorker]:
    worker = ActorWorker(index, work)
    return worker, worker


class RayPool(WorkerPool):
    """A `WorkerPool` whose workers are actors on a Ray cluster: one per CPU it has (or `actors`).

    Args (beyond WorkerPool's):
        address: the cluster: "local" (start one on this machine), "auto" (the running one), a
            "host:port" address, or "" (Ray's default: RAY_ADDRESS, else a running one, else start one).
        actors: how many actors (default: the cluster's CPUs when the pool is built).
    """

    def __init__(
        self,
        fn: Callable[[Any], Any],
        error_value: Callable[[str, str], Any],
        config: PoolConfig,
        initializer: Callable[..., dict[str, Any] | None] | None = None,
        initargs: tuple[Any, ...] = (),
        prepare: Callable[[list[Any]], None] | None = None,
        address: str = "",
        actors: int | None = None,
    ) -> None:
        self._owns_cluster = connect(address)
        self.address = address
        config = dataclasses.replace(config, workers=actors or cluster_cpus())
        super().__init__(fn, error_value, config, initializer, initargs, prepare, launcher=_launch_actor)

    def close(self, timeout: float = 30.0) -> None:
        """As WorkerPool.close, then leave the cluster (and stop it when this pool started it)."""
        try:
            super().close(timeout)
        finally:
            disconnect(self._owns_cluster)
