"""CPU seconds to load every PHYRE ball-tier task id (the service does it at start-up).

Usage: python benchmarks/task_load.py [--repeats 5]

Each repeat is a fresh interpreter (nothing cached), timed with process_time inside it. Prints one
JSON line with min and median CPU seconds, the machine and the commit. This was a test once; a CPU-time
bound belongs here, where a busy machine is a caveat and not a failure.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CODE = (
    "import time; t = time.process_time(); from sim.phyre.tasks import all_task_ids; "
    "ids = all_task_ids(); assert len(ids) == 2500; print(time.process_time() - t)"
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    seconds = [
        float(subprocess.run([sys.executable, "-c", CODE], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout)
        for _ in range(args.repeats)
    ]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    print(json.dumps({"benchmark": "task_load", "cpu_s_min": min(seconds),
                      "cpu_s_median": statistics.median(seconds), "repeats": args.repeats,
                      "machine": platform.machine(), "python": platform.python_version(), "commit": commit}))


if __name__ == "__main__":
    main()
