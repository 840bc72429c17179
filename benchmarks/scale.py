"""Throughput of one batch job: the local process pool vs Ray on one node (Ray's overhead), and Ray on
one node vs two (scaling). Prints one JSON line.

The job is `vaora simulate`'s: N PHYRE actions over many tasks, each line answered by the command's
own `simulate_line`, so the three runs do the same work; only the transport differs. Every run is
warmed up first (workers started, tasks loaded), then timed over the same N lines. The Ray cluster is
real: `ray.cluster_utils.Cluster` on loopback, one CPU per node, nodes added between runs.

    nice -n 5 .venv/bin/python benchmarks/scale.py --items 1500

Needs the extra (`pip install 'vaora-service[ray]'`). On one machine both nodes share its cores, so
the two-node figure is bounded by the cores that are free (the JSON line says how many there are and
the load when it started); on a real cluster each node brings its own.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from service.commands.jsonl import line_job  # noqa: E402
from service.http.app import build_pool, worker_spec  # noqa: E402
from service.http.schemas import SimulateItemIn  # noqa: E402
from service.settings import Settings  # noqa: E402
from service.work import SimulateJob, init_worker, pool_error, prepare_chunk, run_job  # noqa: E402


def _job(line: str) -> SimulateJob:
    """`vaora simulate`'s job for one line (`service.commands.simulate`)."""

    def job(item: SimulateItemIn) -> SimulateJob:
        return SimulateJob(item.env, item.task_id, tuple(item.action), item.action_space, item.tool)

    return line_job(line, SimulateItemIn, job)


def _key(job: SimulateJob) -> tuple[str, str]:
    return (job.env, job.task_id or "")


def _lines(n: int, seed: int) -> list[str]:
    from sim.phyre.tasks import all_task_ids

    rng = random.Random(seed)
    tasks = list(all_task_ids()[::25])
    return [
        json.dumps({"task_id": rng.choice(tasks), "action": [round(rng.random(), 4) for _ in range(3)]})
        for _ in range(n)
    ]


class _Bar:
    def update(self, n: int) -> None:
        pass


def _local(lines: list[str], warm: list[str]) -> float:
    """Items per second on the local WorkerPool, one worker process."""
    pool = build_pool(Settings(workers=1, queue_limit=max(4096, len(lines) + len(warm))), expert=False)
    pool.start()
    try:
        pool.submit([_job(line) for line in warm]).result()
        started = time.perf_counter()
        jobs = [_job(line) for line in lines]
        pool.submit(jobs, [_key(job) for job in jobs]).result()
        return len(lines) / (time.perf_counter() - started)
    finally:
        pool.close()


def _ray(address: str, lines: list[str], warm: list[str]) -> float:
    """Items per second through the Ray batch runner on the cluster at `address`."""
    from service.pool import ray_batch

    work = ray_batch.Work(run_job, pool_error, init_worker, (worker_spec(Settings(), False),), prepare_chunk)
    out: list[object] = []

    def run(batch: list[str]) -> None:
        ray_batch.run_lines(
            batch,
            lambda _line, result: out.append(result),
            to_job=_job,
            is_job=lambda _: True,
            key=_key,
            work=work,
            address=address,
            bar=_Bar(),
        )

    run(warm)
    started = time.perf_counter()
    run(lines)
    return len(lines) / (time.perf_counter() - started)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=1500, help="lines timed per run")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    from ray_testing import two_node_cluster

    from service.pool.ray_cluster import connect, disconnect

    lines, warm = _lines(args.items, args.seed), _lines(200, args.seed + 1)
    load = os.getloadavg()[0]
    local = _local(lines, warm)
    with two_node_cluster() as cluster:
        worker = next(iter(cluster.worker_nodes))
        cluster.remove_node(worker)  # one node first (the head, one CPU)
        connected = connect(cluster.address)  # one driver for both runs: its start is not timed
        try:
            one = _ray(cluster.address, lines, warm)
            cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1")
            cluster.wait_for_nodes()
            two = _ray(cluster.address, lines, warm)
        finally:
            disconnect(connected)
    print(
        json.dumps(
            {
                "benchmark": "scale",
                "job": "vaora simulate (PHYRE)",
                "items": args.items,
                "local_pool_1_worker_items_per_s": round(local, 1),
                "ray_1_node_items_per_s": round(one, 1),
                "ray_2_nodes_items_per_s": round(two, 1),
                "ray_overhead_local_over_ray_1_node": round(local / one, 3),
                "speedup_2_nodes_over_1": round(two / one, 3),
                "cores": len(os.sched_getaffinity(0)),
                "load_at_start": round(load, 2),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
