"""Soak: many clients against `vaora serve` for a bounded time while workers are killed and stopped.

Starts `vaora serve` on a free loopback port (or uses --url with --no-faults), then C clients post
/reward batches (GRPO-like groups of --group completions, mixed with hostile bodies: an unknown field,
a text/plain POST, NaN) for --seconds. Every --fault-every seconds one worker is SIGKILLed, and once a
worker is SIGSTOPped for longer than the item timeout (it must be replaced). Afterwards every request
must have been answered (no connection errors) and every good item scored or failed with a retryable
5xx of the pool.

Prints one JSON line: requests, answers by status code, item errors by code, p50/p99 latency, the
server's RSS (its process and its workers) before and after and every --rss-every seconds (so a
growth after warm-up shows), and what ran.
Example: `nice -n 5 .venv/bin/python benchmarks/soak.py --clients 64 --seconds 60`.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import random
import signal
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.load import STEP_TASKS, TEMPLATE, _commit, _free_port, _task_ids  # noqa: E402

SEED = 20261214  # actions and the choice of hostile bodies derive from it
HOSTILE_EVERY = 10  # one request in ten is hostile
ITEM_TIMEOUT_S = 4  # short, so a stopped worker is replaced within the run


def _rss_kb(pid: int) -> int:
    """Resident memory of a process and its children, in KiB (Linux /proc)."""
    total = 0
    pids = [pid]
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
        pids += [int(c) for c in children]
    except OSError:
        pass
    for p in pids:
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            pass
    return total


def _start(workers: int) -> tuple[str, "asyncio.subprocess.Process | None", object]:
    import subprocess

    port = _free_port()
    env = {**os.environ, "VAORA_PORT": str(port), "VAORA_HOST": "127.0.0.1", "VAORA_WORKERS": str(workers),
           "VAORA_EXPERT": "sim", "VAORA_LOG_LEVEL": "WARNING", "VAORA_ITEM_TIMEOUT_S": str(ITEM_TIMEOUT_S),
           "VAORA_READYZ_DETAIL": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "service", "serve"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        try:
            if httpx.get(url + "/readyz", timeout=5).json()["ready"]:
                return url, None, proc
        except (httpx.HTTPError, ValueError, KeyError):
            pass
        time.sleep(0.5)
    proc.kill()
    raise TimeoutError("server did not become ready")


def _body(rng: random.Random, tasks: list[str], group: int) -> tuple[bytes, str]:
    """A request body and its content type: usually a batch of completions, sometimes a hostile one."""
    if rng.randrange(HOSTILE_EVERY) == 0:
        kind = rng.choice(("unknown_field", "text_plain", "nan", "huge_number"))
        if kind == "unknown_field":
            return json.dumps({"task_id": tasks[0], "completion": "x", "expert_splt": "full"}).encode(), "application/json"
        if kind == "text_plain":
            return b'{"task_id": "00000:000", "completion": "x"}', "text/plain"
        if kind == "nan":
            return b'{"task_id": "00000:000", "completion": "x", "config": {"w_grounding": NaN}}', "application/json"
        return json.dumps({"completion": "x", "outcome": {"objects": [{"name": "A", "x": 1e200, "y": 0,
                                                                       "size": 1}]}}).encode(), "application/json"
    task = rng.choice(tasks)
    items = [{"task_id": task, "completion": TEMPLATE.format(x=rng.randrange(20, 236), y=rng.randrange(20, 200),
                                                           r=rng.randrange(4, 30))} for _ in range(group)]
    return json.dumps({"items": items}).encode(), "application/json"


async def _client(c: int, url: str, stop: float, group: int, tasks: list[str], out: dict) -> None:
    rng = random.Random(SEED + c)
    async with httpx.AsyncClient(base_url=url, timeout=120) as client:
        while time.perf_counter() < stop:
            body, media = _body(rng, tasks, group)
            started = time.perf_counter()
            try:
                response = await client.post("/reward", content=body, headers={"content-type": media})
            except httpx.HTTPError as exc:
                out["status"][f"transport:{type(exc).__name__}"] += 1
                continue
            out["latency"].append(time.perf_counter() - started)
            out["status"][str(response.status_code)] += 1
            if response.status_code == 200:
                for entry in response.json().get("results", []):
                    if "error" in entry:
                        out["item_errors"][entry["error"]["code"]] += 1


async def _faults(server_url: str, stop: float, every: float, out: dict) -> None:
    stopped_once = False
    while time.perf_counter() < stop - every:
        await asyncio.sleep(every)
        async with httpx.AsyncClient(timeout=10) as client:
            workers = (await client.get(server_url + "/readyz")).json()["workers"]
        pids = [w["pid"] for w in workers if w["pid"]]
        if not pids:
            continue
        pid = pids[0]
        if not stopped_once:  # stop one past the item deadline: the pool must replace it
            os.kill(pid, signal.SIGSTOP)
            out["faults"]["sigstop"] += 1
            stopped_once = True
            continue
        os.kill(pid, signal.SIGKILL)
        out["faults"]["sigkill"] += 1


async def _rss(pid: int, stop: float, every: float, out: dict) -> None:
    """The server's RSS with its workers' (MiB) every `every` seconds until `stop`."""
    start = time.perf_counter()
    while time.perf_counter() < stop:
        out["rss"].append((round(time.perf_counter() - start), round(_rss_kb(pid) / 1024)))
        await asyncio.sleep(every)


async def run(args: argparse.Namespace, url: str, pid: int | None = None) -> dict:
    tasks = _task_ids()[:STEP_TASKS]
    out: dict = {"status": Counter(), "item_errors": Counter(), "latency": [], "faults": Counter(), "rss": []}
    stop = time.perf_counter() + args.seconds
    jobs = [_client(c, url, stop, args.group, tasks, out) for c in range(args.clients)]
    if not args.no_faults:
        jobs.append(_faults(url, stop, args.fault_every, out))
    if pid is not None:
        jobs.append(_rss(pid, stop, args.rss_every, out))
    await asyncio.gather(*jobs)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", help="an already running server (faults need the server started here)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--clients", type=int, default=64)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--group", type=int, default=8, help="completions per request")
    parser.add_argument("--fault-every", type=float, default=10.0, help="seconds between injected faults")
    parser.add_argument("--no-faults", action="store_true")
    parser.add_argument("--rss-every", type=float, default=30.0, help="seconds between RSS samples")
    args = parser.parse_args()
    proc = None
    url = args.url
    if url is None:
        url, _, proc = _start(args.workers)
    elif not args.no_faults:
        parser.error("--url needs --no-faults (faults signal the server's own workers)")
    try:
        rss_before = _rss_kb(proc.pid) if proc else None
        result = asyncio.run(run(args, url, proc.pid if proc else None))
        time.sleep(ITEM_TIMEOUT_S + 2)  # the stopped worker's replacement settles
        rss_after = _rss_kb(proc.pid) if proc else None
        ready = httpx.get(url + "/readyz", timeout=10).json()
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(60)
    latency = sorted(result["latency"])
    print(json.dumps({
        "benchmark": "soak",
        "requests": sum(result["status"].values()),
        "answers_by_status": dict(result["status"]),
        "item_errors_by_code": dict(result["item_errors"]),
        "faults": dict(result["faults"]),
        "p50_ms": round(1000 * statistics.median(latency), 1) if latency else None,
        "p99_ms": round(1000 * latency[int(0.99 * (len(latency) - 1))], 1) if latency else None,
        "rss_kib_before": rss_before,
        "rss_kib_after": rss_after,
        "rss_mib_samples": result["rss"],  # (seconds into the run, MiB of the server and its workers)
        "ready_after": ready["ready"],
        "clients": args.clients,
        "seconds": args.seconds,
        "workers": args.workers,
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "commit": _commit(),
    }))


if __name__ == "__main__":
    main()
