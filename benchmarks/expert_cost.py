"""Cost per completion of each expert, end to end: one POST /reward of N completions, distinct actions.

Uses a running `vaora serve` (--url; start one with `vaora serve --workers 2`). Every expert scores the
same N completions (16 tasks x N/16 actions drawn from a fixed seed, each action new to the server's
outcome cache before its first expert: `sim` runs first and simulates them, so the later experts pay
only for what they add: the learned expert's forward pass, the MC/hybrid rollouts). Prints one JSON
line: seconds per request and per completion, median of --repeats, per expert and split.

Example: `.venv/bin/python benchmarks/expert_cost.py --url http://127.0.0.1:8000 --n 128`.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import time

from vaora_client import Client, RewardItem

SEED = 20261218
EXPERTS = (("sim", None), ("dqn", "full"), ("dqn", "cross1"), ("hybrid", "full"), ("mc", None))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--n", type=int, default=128, help="completions per request")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = random.Random(SEED)
    with Client(args.url, timeout=None) as client:
        tasks = client.tasks("phyre", split="cross1-test")[:: 25][:16]
        actions = [[rng.randint(10, 245), rng.randint(10, 245), rng.randint(3, 30)] for _ in range(args.n)]
        items = [(tasks[i % len(tasks)], f"<action>{a}</action>") for i, a in enumerate(actions)]
        out = {}
        for expert, split in EXPERTS:
            batch = [RewardItem("phyre", t, c, expert=expert, expert_split=split) for t, c in items]
            seconds = []
            for _ in range(args.repeats):
                started = time.perf_counter()
                client.reward_batch(batch)
                seconds.append(time.perf_counter() - started)
            median = statistics.median(seconds)
            out[f"{expert}/{split or '-'}"] = {"request_s": round(median, 3), "ms_per_completion": round(1000 * median / args.n, 2)}
    print(json.dumps({"n": args.n, "repeats": args.repeats, "experts": out}))


if __name__ == "__main__":
    main()
