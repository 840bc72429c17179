"""How many PHYRE labels move between two builds of the native core (e.g. two Box2D versions).

Usage:
    python benchmarks/label_change_phyre.py --output A.json [--per-task 4] [--near 2] [--phyre-python V/bin/python]
    python benchmarks/label_change_phyre.py --output B.json --against A.json      # another build installed

Actions: on every one of the 2,500 ball-tier tasks, `--per-task` actions of the expert cache's shared
action set (`expert.cache.action_set`, task i gets columns per_task*i ... wrapping, so the 10,000
columns are all used once at 4 a task) and `--near` of PHYRE's stored solutions perturbed by
N(0, 0.03) (the dev set's `perturbed_solution`; the solutions are read from the official wheel, so
--phyre-python is needed for them). Writes each action's status and first-contact body with the
engine in use; with --against, prints one JSON line: the share of actions whose status differs, by
source and by template, the transitions, and the first-contact change rate.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import phyre_official  # noqa: E402

import sim.phyre.rollout as rollout  # noqa: E402
from expert.cache import action_set  # noqa: E402
from sim.phyre.tasks import all_task_ids  # noqa: E402

SEED = 20261218


def items(per_task: int, near: int, python: str | None) -> list[tuple[str, list[float], str]]:
    """(task_id, action, source) for every task: cache-set actions, then perturbed stored solutions."""
    ids = all_task_ids()
    actions = action_set()
    out = [(task, actions[(per_task * i + k) % len(actions)].tolist(), "cache_set")
           for i, task in enumerate(ids) for k in range(per_task)]
    if near:
        if python is None:
            raise SystemExit("--near needs --phyre-python (PHYRE's stored solutions come from its wheel)")
        out += [(t, a, "near_solution") for t, a in phyre_official.perturbed_solutions(python, ids, near, SEED)]
    return out


def label(task_id: str, actions: list[list[float]]) -> list[tuple[str, int | None]]:
    """(status, first-contact body) of each action, one call into the engine."""
    out = []
    for run in rollout.run_many(task_id, actions, "normalized"):
        if run.invalid_reason is not None or run.trace is None:
            out.append(("INVALID", None))
        else:
            contact = run.trace.first_contact[0] if run.trace.first_contact else None
            out.append(("SOLVED" if run.trace.solved else "NOT_SOLVED", contact))
    return out


def compare(ours: list[dict], theirs: list[dict]) -> dict:
    if [(r["task_id"], r["action"]) for r in ours] != [(r["task_id"], r["action"]) for r in theirs]:
        raise SystemExit("the two files hold different action sets")
    moved = [a["status"] != b["status"] for a, b in zip(ours, theirs, strict=True)]
    valid = [(a, b) for a, b in zip(ours, theirs, strict=True) if "INVALID" not in (a["status"], b["status"])]
    groups: dict[str, dict[str, list[bool]]] = {"source": defaultdict(list), "template": defaultdict(list)}
    for row, m in zip(ours, moved, strict=True):
        groups["source"][row["source"]].append(m)
        groups["template"][row["task_id"][:5]].append(m)
    transitions = Counter(f"{b['status']}->{a['status']}" for a, b in zip(ours, theirs, strict=True)
                          if a["status"] != b["status"])
    return {
        "actions": len(ours), "tasks": len({r["task_id"] for r in ours}),
        "label_change_rate": sum(moved) / len(moved),
        "by_source": {k: {"n": len(v), "changed": sum(v), "rate": sum(v) / len(v)} for k, v in groups["source"].items()},
        "by_template": {k: round(sum(v) / len(v), 4) for k, v in sorted(groups["template"].items())},
        "transitions": dict(transitions),
        "first_contact_change_rate": sum(a["first_contact"] != b["first_contact"] for a, b in valid) / max(1, len(valid)),
        "engine": ours[0]["engine"], "against_engine": theirs[0]["engine"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, required=True)
    parser.add_argument("--against", type=Path, default=None, help="a file this script wrote with another build")
    parser.add_argument("--per-task", type=int, default=4)
    parser.add_argument("--near", type=int, default=2)
    parser.add_argument("--phyre-python", default=phyre_official.DEFAULT_PYTHON)
    args = parser.parse_args()
    if args.against is not None:
        theirs = json.loads(args.against.read_text())
        todo = [(r["task_id"], r["action"], r["source"]) for r in theirs]
    else:
        todo = items(args.per_task, args.near, args.phyre_python)
    import phyre_native

    engine = f"{type(rollout.ENGINE).__name__} {Path(phyre_native.__file__).parent}"
    by_task: dict[str, list[int]] = defaultdict(list)
    for i, (task, _, _) in enumerate(todo):
        by_task[task].append(i)
    labels: list[tuple[str, int | None]] = [("", None)] * len(todo)
    for task, idx in by_task.items():
        for i, got in zip(idx, label(task, [todo[i][1] for i in idx]), strict=True):
            labels[i] = got
    rows = [{"task_id": t, "action": a, "source": s, "status": st, "first_contact": fc, "engine": engine}
            for (t, a, s), (st, fc) in zip(todo, labels, strict=True)]
    args.output.write_text(json.dumps(rows))
    if args.against is not None:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
        print(json.dumps({"benchmark": "label_change_phyre", **compare(rows, theirs), "commit": commit}))


if __name__ == "__main__":
    main()
