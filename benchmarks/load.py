"""Load on the HTTP reward server: a GRPO step over HTTP vs in-process, and throughput at concurrency 1/8/64.

Starts `vaora serve` on a free loopback port (or uses --url), then measures with httpx (async):

* step: one POST /reward of STEP completions (64 tasks x 8 samples), fresh actions every repeat so no
  outcome is cached from an earlier repeat. Two kinds of step: `unique` (8 different actions per task)
  and `grpo` (8 samples drawing from 4 actions per task, as a GRPO group repeats itself).
* inproc: the same step scored by the same worker pool (`service.http.app.build_pool`, same workers) with
  no HTTP in between, interleaved with the HTTP repeats; `http_over_inproc_throughput` is the ratio of
  the two throughputs (1.0 = no overhead, 0.9 = 10% overhead).
* scaling: one HTTP step each of 512, 1,024 and 4,096 distinct completions (8 a task), seconds and
  seconds per 1,000 completions (flat = linear).
* floor: the rollouts of a 512-step over (workers x the native core's rollouts per CPU-second, measured
  here in the same run on 400 of the step's actions): the step's time with zero overhead.
* concurrency: C clients each posting groups of --group completions for --seconds; completions/s and
  p50/p99 request latency; `64_over_8_throughput`.
* worker RSS (MB, /proc) after the warm-up and at the end.

Prints one JSON line. Example: `.venv/bin/python benchmarks/load.py --expert sim`.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

SEED = 20260101  # fixed inputs: task choice and actions derive from it
STEP_TASKS = 64  # a GRPO step: 64 prompts x 8 samples = 512 completions
GROUP = 8
GRPO_DISTINCT = 4  # distinct actions per group in the `grpo` step
TEMPLATE = (
    "<scene_reasoning>The green ball must reach the blue ball.</scene_reasoning>\n<scene_answer>\n"
    "[GREEN BALL] is at [BOTTOM] [90, 196] with size [15].\n[BLUE BALL] is at [BOTTOM-RIGHT] [192, 188] with "
    "size [31].\n[BLACK BAR] is at [CENTER] [128, 128] with size [80].\n</scene_answer>\n"
    "<causal_actions_reasoning>Drop the red ball so it pushes the green ball right, towards the blue ball; "
    "the bar deflects it on the way.</causal_actions_reasoning>\n<causal_actions_answer>\n"
    "[RED BALL] will PUSH the [GREEN BALL] to the RIGHT at [90, 181].\n"
    "[GREEN BALL] will move RIGHT.\n</causal_actions_answer>\n"
    "<placement_reasoning>Above and left of the green ball, in the upper half of the scene."
    "</placement_reasoning>\n"
    "<placement_answer>\n[RED BALL] is located at the [TOP-LEFT] of the [GREEN BALL].\n"
    "[RED BALL] is located at the [TOP] of the [WHOLE SCENE].\n</placement_answer>\n"
    "<action>\n[{x}, {y}, {r}]\n</action>"
)


def _task_ids(count: int = STEP_TASKS) -> list[str]:
    import sim

    ids = sim.get("phyre").task_ids()
    return [ids[(i * 39) % len(ids)] for i in range(count)]


def step_items(tasks: list[str], repeat: int, kind: str, expert: str) -> list[dict]:
    """STEP_TASKS x GROUP reward items; actions are new for every `repeat`."""
    items = []
    for t, task in enumerate(tasks):
        for k in range(GROUP):
            j = k if kind == "unique" else k % GRPO_DISTINCT
            h = (SEED + 7919 * repeat + 104729 * t + 1299709 * j) % 2**31
            x, y, r = 10 + h % 236, 10 + (h // 236) % 160, 4 + (h // 37760) % 24
            items.append(
                {
                    "env": "phyre",
                    "task_id": task,
                    "expert": expert,
                    "completion": TEMPLATE.format(x=x, y=y, r=r),
                }
            )
    return items


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def start_server(workers: int, expert: str) -> tuple[str, subprocess.Popen]:
    """`vaora serve` on a free port, waited for."""
    port = _free_port()
    env = {
        **os.environ,
        "VAORA_PORT": str(port),
        "VAORA_HOST": "127.0.0.1",
        "VAORA_WORKERS": str(workers),
        "VAORA_EXPERT": expert,
        "VAORA_LOG_LEVEL": "WARNING",
        "VAORA_READYZ_DETAIL": "1",  # worker pids, for their RSS
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "service", "serve"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        try:
            checks = httpx.get(url + "/readyz", timeout=5).json()["checks"]
            if checks["pool"] and checks["tasks"]:
                return url, proc
        except (httpx.HTTPError, ValueError, KeyError):
            pass
        time.sleep(0.3)
    proc.kill()
    raise TimeoutError("server did not become ready")


async def http_step(client: httpx.AsyncClient, items: list[dict]) -> float:
    """Seconds for one POST /reward of the whole step (checks every item was scored)."""
    started = time.perf_counter()
    response = await client.post("/reward", json={"items": items})
    seconds = time.perf_counter() - started
    results = response.json()["results"]
    assert len(results) == len(items) and not any("error" in r for r in results), results[:1]
    return seconds


def inproc_step(pool: object, items: list[dict]) -> float:
    """Seconds for the same step on a worker pool in this process (no HTTP)."""
    from service.http.edge.reward import reward_job
    from service.http.limits import Limits
    from service.http.schemas import RewardItemIn
    from service.settings import Settings

    limits = Limits.of(Settings())
    started = time.perf_counter()
    jobs = [reward_job(RewardItemIn.model_validate(item), limits) for item in items]
    results = pool.submit(jobs, [(j.env, j.task_id) for j in jobs]).result()  # type: ignore[attr-defined]
    seconds = time.perf_counter() - started
    assert not any(hasattr(r, "code") for r in results)
    return seconds


async def concurrency(
    url: str, clients: int, seconds: float, group: int, tasks: list[str], expert: str
) -> dict:
    """C clients posting groups of `group` completions for `seconds`: completions/s, p50/p99 latency."""
    latencies: list[float] = []
    done = 0
    stop = time.perf_counter() + seconds

    async def client_loop(c: int, client: httpx.AsyncClient) -> None:
        nonlocal done
        n = 0
        while time.perf_counter() < stop:
            items = step_items([tasks[(c * 13 + n) % len(tasks)]], 1000 + c * 100_000 + n, "unique", expert)[
                :group
            ]
            started = time.perf_counter()
            response = await client.post("/reward", json={"items": items})
            latencies.append(time.perf_counter() - started)
            assert response.status_code == 200, response.text[:200]
            done += len(items)
            n += 1

    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        started = time.perf_counter()
        await asyncio.gather(*(client_loop(c, client) for c in range(clients)))
        elapsed = time.perf_counter() - started
    latencies.sort()
    return {
        "clients": clients,
        "completions_per_s": round(done / elapsed, 1),
        "p50_ms": round(1000 * latencies[len(latencies) // 2], 1),
        "p99_ms": round(1000 * latencies[min(len(latencies) - 1, int(0.99 * len(latencies)))], 1),
        "requests": len(latencies),
    }


def worker_rss(url: str) -> list[float]:
    """Resident MB of each pool worker of the server (pids from /readyz, shown with VAORA_READYZ_DETAIL)."""
    from procs import rss_mb

    workers = httpx.get(url + "/readyz", timeout=10).json()["workers"]
    return [round(rss_mb(w["pid"]), 1) for w in workers if w.get("pid")]


def core_rate(tasks: list[str], expert: str) -> float:
    """The native core's rollouts per CPU-second on 400 of a step's actions (outcomes built), here and now."""
    from sim.phyre.rollout import outcome_of, run
    from service.vaora import parse

    actions = [(item["task_id"], parse(item["completion"]).action) for item in step_items(tasks, 997, "unique",
                                                                                         expert)[:400]]
    for task, action in actions[:50]:  # tasks loaded
        outcome_of(run(task, action, "pixel"))
    started = time.process_time()
    for task, action in actions:
        outcome_of(run(task, action, "pixel"))
    return len(actions) / (time.process_time() - started)


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        return "unknown"


async def main_async(args: argparse.Namespace, url: str, pool: object) -> dict:
    """HTTP and in-process steps, interleaved repeat by repeat (same machine load); scaling; concurrency."""
    tasks = _task_ids()
    out: dict = {"steps": {}}
    async with httpx.AsyncClient(base_url=url, timeout=120) as client:
        await http_step(client, step_items(tasks, 999, "unique", args.expert))  # warm-up
        inproc_step(pool, step_items(tasks, 998, "unique", args.expert))
        for kind in ("unique", "grpo"):
            http_times, inproc_times = [], []
            for r in range(args.repeats):
                http_times.append(await http_step(client, step_items(tasks, 2 * r, kind, args.expert)))
                inproc_times.append(inproc_step(pool, step_items(tasks, 2 * r + 1, kind, args.expert)))
            h, i = statistics.median(http_times), statistics.median(inproc_times)
            out["steps"][kind] = {
                "http_s_min": round(min(http_times), 3),
                "http_s_median": round(h, 3),
                "inproc_s_min": round(min(inproc_times), 3),
                "inproc_s_median": round(i, 3),
                "http_over_inproc_throughput": round(i / h, 3),
                "completions_per_s_http": round(STEP_TASKS * GROUP / h, 1),
            }
        out["worker_rss_mb_fresh"] = worker_rss(url)
        scaling = []
        for size in args.scaling:
            seconds = await http_step(client, step_items(_task_ids(size // GROUP), 3000 + size, "unique", args.expert))
            scaling.append({"completions": size, "http_s": round(seconds, 3),
                            "s_per_1000": round(1000 * seconds / size, 3)})
        out["scaling"] = scaling
    rate = core_rate(tasks, args.expert)
    out["floor"] = {"core_rollouts_per_cpu_s": round(rate, 1),
                    "step_512_floor_s": round(STEP_TASKS * GROUP / (args.workers * rate), 3)}
    out["floor"]["unique_http_over_floor"] = round(out["steps"]["unique"]["http_s_median"]
                                                   / out["floor"]["step_512_floor_s"], 3)
    out["concurrency"] = [
        await concurrency(url, c, args.seconds, args.group, tasks, args.expert) for c in (1, 8, 64)
    ]
    by_clients = {c["clients"]: c for c in out["concurrency"]}
    out["64_over_8_throughput"] = round(by_clients[64]["completions_per_s"] / by_clients[8]["completions_per_s"], 3)
    out["worker_rss_mb_end"] = worker_rss(url)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", help="an already running server (else one is started)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--expert", default="sim", choices=("dqn", "mc", "hybrid", "sim", "none"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0, help="per concurrency level")
    parser.add_argument(
        "--group", type=int, default=GROUP, help="completions per request in the concurrency runs"
    )
    parser.add_argument("--scaling", type=int, nargs="*", default=[512, 1024, 4096],
                        help="step sizes of the scaling run (multiples of 8)")
    args = parser.parse_args()

    from service.http.app import build_pool
    from service.settings import Settings

    # The in-process reference: the same kind of pool (same workers), idle while HTTP runs.
    pool = build_pool(Settings(workers=args.workers, expert=args.expert))
    pool.start()
    proc = None
    url = args.url
    try:
        if url is None:
            url, proc = start_server(args.workers, args.expert)
        while not pool.stats().ready:
            time.sleep(0.1)
        load_at_start = round(os.getloadavg()[0], 2)
        result = asyncio.run(main_async(args, url, pool))
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(60)
        pool.close()
    result.update(
        {
            "benchmark": "load",
            "step_completions": STEP_TASKS * GROUP,
            "workers": args.workers,
            "expert": args.expert,
            "repeats": args.repeats,
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "commit": _commit(),
            "load_avg_1m": round(os.getloadavg()[0], 2),
            "load_avg_1m_at_start": load_at_start,
        }
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
