"""Where a GRPO step's milliseconds go: py-spy over the API process and its workers during 512-completion steps.

Usage: python benchmarks/profile_step.py [--steps 5] [--kind unique|grpo] [--expert sim] [--out DIR]

Starts `vaora serve` (2 workers), warms it with one step, then attaches `py-spy record --subprocesses
--format raw` (`--rate` samples/s of every thread that is not idle) to the server for `--steps`
POST /reward steps of `benchmarks/load.py` (fresh actions each), stops it and prints the table of
`benchmarks/profile_table.py` per process role, with the steps' wall times. Needs py-spy
(`pip install py-spy`, root or ptrace rights). The raw stacks are kept in --out for a flame graph.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from load import _task_ids, start_server, step_items  # noqa: E402
from profile_table import table  # noqa: E402


def _py_spy() -> str:
    """py-spy beside this Python (a venv's bin), else the one on PATH."""
    beside = Path(sys.executable).parent / "py-spy"
    return str(beside) if beside.exists() else "py-spy"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--kind", choices=("unique", "grpo"), default="unique")
    parser.add_argument("--expert", default="sim")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rate", type=int, default=250)
    parser.add_argument("--out", type=Path, default=Path("runs/profile"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    raw = args.out / f"step-{args.kind}-{args.expert}.txt"
    url, server = start_server(args.workers, args.expert)
    tasks = _task_ids()
    walls = []
    try:
        with httpx.Client(base_url=url, timeout=120) as client:
            client.post("/reward", json={"items": step_items(tasks, 500, args.kind, args.expert)})  # warm-up
            spy = subprocess.Popen([_py_spy(), "record", "--pid", str(server.pid), "--subprocesses", "--rate",
                                    str(args.rate), "--format", "raw", "--output", str(raw)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(2.0)  # py-spy attaches to the server and its workers
            for r in range(args.steps):
                items = step_items(tasks, 600 + r, args.kind, args.expert)
                started = time.perf_counter()
                response = client.post("/reward", json={"items": items})
                walls.append(time.perf_counter() - started)
                assert response.status_code == 200
            spy.send_signal(signal.SIGINT)
            spy.wait(60)
    finally:
        server.terminate()
        server.wait(60)
    ms = 1000 / args.rate
    counts = table(raw)
    per_step = {who: {part: round(n * ms / args.steps, 1) for part, n in c.most_common()}
                for who, c in counts.items()}
    print(json.dumps({"benchmark": "profile_step", "kind": args.kind, "expert": args.expert,
                      "steps": args.steps, "step_wall_s": [round(w, 3) for w in walls],
                      "ms_per_step_by_part": per_step, "raw": str(raw),
                      "load_avg_1m": round(os.getloadavg()[0], 2)}))


if __name__ == "__main__":
    main()
