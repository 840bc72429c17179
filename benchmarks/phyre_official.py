"""The official PHYRE simulator, run as a subprocess: the phyre 0.2.2 wheel from PyPI in a Python 3.9 venv.

The wheel's compiled simulator is built for CPython 3.9 only, so the benchmarks talk to it through a
child process of that venv's interpreter (`--phyre-python`, default $VAORA_PHYRE_PYTHON). Make one:

    PYENV_VERSION=3.9.18 python3.9 -m venv V && V/bin/pip install phyre==0.2.2

Everything here is read from the wheel as installed (its tasks, its stored solutions in
phyre/data/evaluations, its `ActionSimulator.simulate_action`); nothing of it is copied.
"""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Sequence

import numpy as np

DEFAULT_PYTHON = os.environ.get("VAORA_PHYRE_PYTHON")

# PHYRE's stored ball-tier solutions (the wheel's data/evaluations) of the given tasks.
_SOLUTIONS = r"""
import json, pathlib, sys, joblib, phyre
wanted = set(json.load(sys.stdin))
found = []
for path in sorted((pathlib.Path(phyre.__file__).parent / 'data' / 'evaluations').glob('*.lzma')):
    for task, tiers in joblib.load(path)['eval_stats'].items():
        if task in wanted:
            found += [[task, [float(x) for x in a]] for a in tiers['ball']['solutions']]
json.dump(found, sys.stdout)
"""
# The official status of each (task, action): SOLVED, NOT_SOLVED or INVALID (the wheel's INVALID_INPUT).
_SIMULATE = r"""
import json, sys, phyre
items = json.load(sys.stdin)
simulator = phyre.initialize_simulator(sorted({t for t, _ in items}), 'ball')
index = {t: i for i, t in enumerate(simulator.task_ids)}
names = {phyre.SimulationStatus.SOLVED: 'SOLVED', phyre.SimulationStatus.NOT_SOLVED: 'NOT_SOLVED',
         phyre.SimulationStatus.INVALID_INPUT: 'INVALID'}
json.dump([names[simulator.simulate_action(index[t], a, need_images=False).status] for t, a in items],
          sys.stdout)
"""


def _run(python: str, script: str, payload: object) -> object:
    done = subprocess.run([python, "-c", script], input=json.dumps(payload), capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{python} (the official phyre) failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout)


def version(python: str) -> str:
    """The installed phyre's version string, e.g. '0.2.2'."""
    script = "import importlib.metadata as m, json, sys; json.dump(m.version('phyre'), sys.stdout)"
    return str(_run(python, script, None))


def stored_solutions(python: str, task_ids: Sequence[str]) -> list[tuple[str, list[float]]]:
    """PHYRE's stored ball-tier solutions of `task_ids`, as (task_id, action) pairs."""
    return [(task, action) for task, action in _run(python, _SOLUTIONS, list(task_ids))]


def perturbed_solutions(python: str, task_ids: Sequence[str], per_task: int, seed: int,
                        noise: float = 0.03) -> list[tuple[str, list[float]]]:
    """`per_task` near-solution actions a task: its stored solutions in turn plus N(0, noise) (the dev
    set's `perturbed_solution`; not clipped, so some fall outside [0, 1] and are INVALID)."""
    by_task: dict[str, list[list[float]]] = {}
    for task, action in stored_solutions(python, task_ids):
        by_task.setdefault(task, []).append(action)
    rng = np.random.default_rng(seed)
    out = []
    for task in task_ids:
        solutions = by_task.get(task, [])
        for k in range(per_task if solutions else 0):
            out.append((task, (np.array(solutions[k % len(solutions)]) + rng.normal(0, noise, 3)).tolist()))
    return out


def statuses(python: str, items: Sequence[tuple[str, Sequence[float]]]) -> list[str]:
    """The official simulator's status of each (task_id, normalised action)."""
    return list(_run(python, _SIMULATE, [[t, [float(x) for x in a]] for t, a in items]))
