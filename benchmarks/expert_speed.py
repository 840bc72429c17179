"""Seconds to score 10,000 actions of one task with the shipped expert on one core (scene encoding included).

Usage: python benchmarks/expert_speed.py [--split full] [--repeats 5]

Fixed seed and tasks (the first task of each template). Each repeat clears the expert's scene cache,
so a repeat pays one scene encoding plus 10,000 actions (validity check, head). The reference is
the MC expert (`expert.mc_p_success`, K=16) on 20 of the same actions, to show the cost gap, and the
hybrid expert (`expert.HybridExpert`, K=4, one action per call as a reward item asks) on those 20.
Prints one JSON line with min and median per task (CPU seconds, time.process_time).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from expert import HYBRID_K, MC_K, HybridExpert, load_path, mc_p_success  # noqa: E402
from expert.weights import weights_path  # noqa: E402
from sim.phyre.tasks import TEMPLATES, all_task_ids  # noqa: E402

SEED = 20261214
N_ACTIONS = 10_000
MC_ACTIONS = 20


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--split", default="full")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    expert = load_path(weights_path(args.split), args.split)
    actions = np.random.default_rng(SEED).uniform(size=(N_ACTIONS, 3))
    tasks = [next(i for i in all_task_ids() if i.startswith(t)) for t in TEMPLATES]
    expert.p_success(tasks[0], actions[:10])  # one-off torch setup
    times = []
    for _ in range(args.repeats):
        expert._features.clear()
        start = time.process_time()
        for task in tasks:
            expert.p_success(task, actions)
        times.append((time.process_time() - start) / len(tasks))
    start = time.process_time()
    for i in range(MC_ACTIONS):
        mc_p_success(tasks[i % len(tasks)], actions[i], k=MC_K)
    mc = (time.process_time() - start) / MC_ACTIONS
    hybrid_expert, start = HybridExpert(expert, k=HYBRID_K), time.process_time()
    for i in range(MC_ACTIONS):
        hybrid_expert.p_success(tasks[i % len(tasks)], actions[i:i + 1])
    hybrid = (time.process_time() - start) / MC_ACTIONS
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    print(json.dumps({
        "benchmark": "expert_speed", "split": args.split, "actions": N_ACTIONS,
        "seconds_per_task_min": round(min(times), 4), "seconds_per_task_median": round(statistics.median(times), 4),
        "mc_seconds_per_action": round(mc, 4), "mc_k": MC_K,
        "hybrid_seconds_per_action": round(hybrid, 4), "hybrid_k": HYBRID_K,
        "machine": platform.machine(), "python": platform.python_version(), "torch": torch.__version__,
        "numpy": np.__version__, "commit": commit,
    }))


if __name__ == "__main__":
    main()
