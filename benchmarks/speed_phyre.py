"""PHYRE rollouts per second on one core: ours, and the official PHYRE simulator in the same run.

Usage: python benchmarks/speed_phyre.py [--per-template 40] [--repeats 3] [--engine native|pybox2d]
                                        [--phyre-python V/bin/python]

Actions: random valid actions (PHYRE's in-scene and occlusion checks) on random tasks of all 25
templates, fixed seed, full semantics (up to 1000 steps, 180-step success rule, outcome extraction).
The reference runs `ActionSimulator.simulate_action(need_images=False)` of the official phyre 0.2.2
wheel from PyPI on the same actions, in a subprocess of a Python 3.9 venv that has it
(`--phyre-python`, default $VAORA_PHYRE_PYTHON; benchmarks/phyre_official.py says how to make one).
Times are CPU seconds of the process (time.process_time), so other load on the machine does not
count against either side. Prints one JSON line with min and median of the repeats and rollouts/s.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import phyre_official  # noqa: E402

import sim.phyre.rollout as rollout  # noqa: E402
from sim.phyre.actions import map_normalized, occluded_body  # noqa: E402
from sim.phyre.rollout import outcome_of, run  # noqa: E402
from sim.phyre.tasks import TEMPLATES, load_scene, split_task_ids  # noqa: E402

SEED = 20261213
# The reference runs one timed pass per line it reads, so that its passes alternate with ours
# and both see the same machine load.
REFERENCE = r"""
import json, sys, time, phyre
items = json.load(open(sys.argv[1]))
tasks = sorted({t for t, _ in items})
simulator = phyre.initialize_simulator(tasks, 'ball')
index = {t: i for i, t in enumerate(simulator.task_ids)}
print('ready', flush=True)
for _ in sys.stdin:
    start = time.process_time()
    for task, action in items:
        simulator.simulate_action(index[task], action, need_images=False, need_featurized_objects=False)
    print(time.process_time() - start, flush=True)
"""


def sample_actions(per_template: int) -> list[tuple[str, list[float]]]:
    """Random valid actions, `per_template` for each of the 25 templates (fixed seed)."""
    rng = np.random.default_rng(SEED)
    ids = split_task_ids("full")
    out: list[tuple[str, list[float]]] = []
    for template in TEMPLATES:
        tasks = [t for t in ids if t.startswith(template)]
        while sum(t.startswith(template) for t, _ in out) < per_template:
            task = tasks[rng.integers(len(tasks))]
            action = rng.random(3).tolist()
            mapped = map_normalized(action)
            if mapped.invalid_reason is None and occluded_body(load_scene(task), mapped.ball) is None:
                out.append((task, action))
    return out


def time_ours(items: list[tuple[str, list[float]]], repeats: int) -> list[float]:
    """Seconds per pass over `items`, each rollout with its Outcome extracted."""
    times = []
    for _ in range(repeats):
        start = time.process_time()
        for task, action in items:
            outcome_of(run(task, action, "normalized"))
        times.append(time.process_time() - start)
    return times


class Reference:
    """The official PHYRE simulator in a Python 3.9 subprocess, timed one pass at a time."""

    def __init__(self, python: str, items: list[tuple[str, list[float]]]) -> None:
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump(items, f)
        self.proc = subprocess.Popen([python, "-c", REFERENCE, f.name], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline().strip() == "ready"

    def time_pass(self) -> float:
        """Seconds for one pass over the items."""
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self) -> None:
        """End the subprocess."""
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-template", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--phyre-python", default=phyre_official.DEFAULT_PYTHON,
                        help="a Python 3.9 with phyre==0.2.2 (default $VAORA_PHYRE_PYTHON)")
    parser.add_argument("--engine", choices=rollout.ENGINES, default=None, help="default: native when installed")
    args = parser.parse_args()
    if args.engine:
        rollout.ENGINE = rollout.make_engine(args.engine)
    items = sample_actions(args.per_template)
    # Per-task caches (scene, Box2D definitions, geometry, objects) are filled before timing, as the
    # reference has its tasks loaded by initialize_simulator before its timed passes.
    time_ours(items, 1)
    reference = Reference(args.phyre_python, items) if args.phyre_python else None
    ours, ref = [], []
    for _ in range(args.repeats):  # alternate passes: both see the same load
        ours += time_ours(items, 1)
        if reference is not None:
            ref.append(reference.time_pass())
    result = {
        "benchmark": "speed_phyre",
        "engine": type(rollout.ENGINE).__name__,
        "rollouts": len(items),
        "ours_seconds_min": round(min(ours), 4),
        "ours_seconds_median": round(statistics.median(ours), 4),
        "ours_rollouts_per_s": round(len(items) / min(ours), 1),
    }
    if reference is not None:
        reference.close()
        result.update({
            "reference": f"phyre {phyre_official.version(args.phyre_python)} (PyPI wheel)",
            "reference_seconds_min": round(min(ref), 4),
            "reference_seconds_median": round(statistics.median(ref), 4),
            "reference_rollouts_per_s": round(len(items) / min(ref), 1),
            "ours_over_reference_min": round(min(ref) / min(ours), 3),
            "ours_over_reference_median": round(statistics.median(ref) / statistics.median(ours), 3),
        })
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    result.update({"python": platform.python_version(), "machine": platform.machine(), "commit": commit})
    print(json.dumps(result))


if __name__ == "__main__":
    main()
