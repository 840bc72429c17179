"""The batch path against the official PHYRE, per CPU-second, on the same actions in the same run.

Usage: python benchmarks/batch_speed.py [--tasks 125] [--per-task 12] [--repeats 3]
                                        [--phyre-python V/bin/python]

Actions: `--per-task` random valid pixel actions ([x, y, r] integers, PHYRE's in-scene and occlusion
checks) on each of `--tasks` tasks spread over the 25 templates, fixed seed. Ours: `vaora simulate
--workers 1` on a JSONL of /simulate items (the same actions as PHYRE-normalised numbers that map to
the same balls, `sim.phyre.actions.pixel_to_normalized`) and `vaora reward --workers 1 --expert sim` on
a JSONL of full VAORA completions whose `<action>` is the pixel action. Each command's CPU time is its
process's and its worker's (`getrusage(RUSAGE_CHILDREN)`), start-up included; `*_startup_cpu_s` is the
same command on a one-line input, and `*_steady_*` leave that start-up out. The reference is the
official phyre 0.2.2 wheel's `ActionSimulator.simulate_action(need_images=False)` on the same
normalised actions, its other defaults kept, timed in its own process (`time.process_time`, tasks
loaded before), one pass alternating with each pass of ours so both see the same load.
Prints one JSON line; `*_over_reference` are ratios of rollouts per CPU-second (min of the repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import phyre_official  # noqa: E402
from load import TEMPLATE  # noqa: E402  (the same full completion as the load benchmark)
from speed_phyre import REFERENCE  # noqa: E402  (the reference's timed loop)

SEED = 20261218


def sample(tasks: int, per_task: int) -> list[tuple[str, tuple[int, int, int]]]:
    """`per_task` valid pixel actions on each of `tasks` tasks spread over the templates (fixed seed)."""
    from sim.phyre.actions import map_pixel, occluded_body
    from sim.phyre.tasks import TEMPLATES, load_scene, split_task_ids

    rng = np.random.default_rng(SEED)
    ids = split_task_ids("full")
    by_template = {t: [i for i in ids if i.startswith(t)] for t in TEMPLATES}
    chosen: list[str] = []
    while len(chosen) < tasks:
        pool = by_template[TEMPLATES[len(chosen) % len(TEMPLATES)]]
        task = pool[int(rng.integers(len(pool)))]
        if task not in chosen:
            chosen.append(task)
    out = []
    for task in chosen:
        scene = load_scene(task)
        found = 0
        while found < per_task:
            action = (int(rng.integers(0, 256)), int(rng.integers(0, 256)), int(rng.integers(2, 33)))
            mapped = map_pixel(action)
            if mapped.invalid_reason is None and occluded_body(scene, mapped.ball) is None:
                out.append((task, action))
                found += 1
    return out


def write_inputs(items: list[tuple[str, tuple[int, int, int]]], folder: Path) -> dict[str, Path]:
    """The /simulate and /reward JSONL inputs (and their one-line start-up twins); the reference's actions."""
    from sim.phyre.actions import pixel_to_normalized

    normalized = pixel_to_normalized(np.array([a for _, a in items], dtype=np.float64)).tolist()
    simulate = [json.dumps({"id": i, "task_id": t, "action": a}) for i, ((t, _), a) in enumerate(zip(items, normalized))]
    reward = [
        json.dumps({"id": i, "task_id": t, "completion": TEMPLATE.format(x=x, y=y, r=r)})
        for i, (t, (x, y, r)) in enumerate(items)
    ]
    paths = {}
    for name, lines in (("simulate", simulate), ("reward", reward)):
        paths[name] = folder / f"{name}.jsonl"
        paths[name].write_text("\n".join(lines) + "\n")
        paths[f"{name}_one"] = folder / f"{name}_one.jsonl"
        paths[f"{name}_one"].write_text(lines[0] + "\n")
    paths["reference"] = folder / "reference.json"
    paths["reference"].write_text(json.dumps([[t, a] for (t, _), a in zip(items, normalized)]))
    return paths


def cpu_of(command: list[str]) -> float:
    """CPU seconds (user + system) of a command and every process it waited for."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(command, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def vaora(kind: str, source: Path, out: Path) -> list[str]:
    """The batch command on one worker."""
    extra = ["--expert", "sim"] if kind == "reward" else []
    return [sys.executable, "-m", "service", kind, "--workers", "1", "--input", str(source), "--output", str(out),
            "--overwrite", "--quiet", *extra]


class Reference:
    """The official simulator in its Python 3.9 process, one timed pass per request."""

    def __init__(self, python: str, items_path: Path) -> None:
        self.proc = subprocess.Popen([python, "-c", REFERENCE, str(items_path)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None and self.proc.stdout.readline().strip() == "ready"

    def time_pass(self) -> float:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait()


def check_outputs(path: Path, n: int, key: str) -> None:
    """Every line answered, none with an error."""
    lines = path.read_text().splitlines()
    assert len(lines) == n, (len(lines), n)
    bad = [line for line in lines if key not in json.loads(line)]
    assert not bad, bad[:1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=125)
    parser.add_argument("--per-task", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--phyre-python", default=phyre_official.DEFAULT_PYTHON,
                        help="a Python 3.9 with phyre==0.2.2 (default $VAORA_PHYRE_PYTHON)")
    parser.add_argument("--only", choices=("simulate", "reward"), default=None, help="time one command only")
    args = parser.parse_args()
    items = sample(args.tasks, args.per_task)
    n = len(items)
    kinds = [args.only] if args.only else ["simulate", "reward"]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paths = write_inputs(items, folder)
        reference = Reference(args.phyre_python, paths["reference"]) if args.phyre_python else None
        times: dict[str, list[float]] = {k: [] for k in (*kinds, *(f"{k}_one" for k in kinds), "reference")}
        for _ in range(args.repeats):  # alternate: every side sees the same load
            for kind in kinds:
                times[kind].append(cpu_of(vaora(kind, paths[kind], folder / f"{kind}.out")))
                check_outputs(folder / f"{kind}.out", n, "status" if kind == "simulate" else "reward")
                times[f"{kind}_one"].append(cpu_of(vaora(kind, paths[f"{kind}_one"], folder / "one.out")))
            if reference is not None:
                times["reference"].append(reference.time_pass())
        if reference is not None:
            reference.close()
    result: dict = {"benchmark": "batch_speed", "rollouts": n, "tasks": args.tasks}
    ref = min(times["reference"]) if reference is not None else None
    if ref is not None:
        result["reference"] = f"phyre {phyre_official.version(args.phyre_python)} (PyPI wheel)"
        result["reference_cpu_s"] = round(ref, 3)
        result["reference_rollouts_per_cpu_s"] = round(n / ref, 1)
    for kind in kinds:
        whole, startup = min(times[kind]), statistics.median(times[f"{kind}_one"])
        steady = max(1e-9, whole - startup)
        result.update({
            f"{kind}_cpu_s": round(whole, 3),
            f"{kind}_startup_cpu_s": round(startup, 3),
            f"{kind}_rollouts_per_cpu_s": round(n / whole, 1),
            f"{kind}_steady_rollouts_per_cpu_s": round((n - 1) / steady, 1),
        })
        if ref is not None:
            result[f"{kind}_over_reference"] = round(ref / whole, 3)
            result[f"{kind}_steady_over_reference"] = round(ref * (n - 1) / n / steady, 3)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    result.update({"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
                   "commit": commit, "load_avg_1m": round(os.getloadavg()[0], 2),
                   "at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    print(json.dumps(result))


if __name__ == "__main__":
    main()
