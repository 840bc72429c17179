"""Pass@k from k sampled attempts per task, as in the paper (Virtual Tools: fewest attempts over tools)."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "DEFAULT_KS",
    "PassAtK",
    "check_task_ids",
    "failed_of",
    "pass_at_k",
    "readable_records",
    "success_of",
    "table",
]

# Paper, Sec. "Evaluation": Pass@k for k in {1, 3, 5}, "the fraction of tasks solved within k attempts";
# on Virtual Tools "a task is considered solved at the minimum number of attempts required across all tools".
DEFAULT_KS = (1, 3, 5)
DEFAULT_ENV = "phyre"  # for records without an `env`


@dataclass(frozen=True, slots=True)
class PassAtK:
    """Pass@k of one environment.

    Args:
        env: Environment name.
        tasks: Tasks evaluated.
        samples: Attempts read.
        min_attempts: Fewest attempts any (task, tool) has; below max(k) the larger k are lower bounds.
        pass_at: k → fraction of tasks solved within k attempts (0..1; `percent` for the paper's units).
        errors: Attempts that could not be scored (an `error` line): counted as failed attempts.
    """

    env: str
    tasks: int
    samples: int
    min_attempts: int
    pass_at: Mapping[int, float]
    errors: int = 0

    def percent(self) -> dict[int, float]:
        """Pass@k in percent, as the paper's tables and `vaora-client passk` print it."""
        return {k: 100.0 * v for k, v in self.pass_at.items()}


def success_of(record: Mapping[str, Any]) -> bool | None:
    """A record's success: `success`/`solved`, or inside `reward`/`result`/`outcome`; None when absent."""
    for holder in (record, record.get("reward"), record.get("result"), record.get("outcome")):
        if isinstance(holder, Mapping):
            for key in ("success", "solved"):
                if isinstance(holder.get(key), bool | int):
                    return bool(holder[key])
            status = holder.get("action_status", holder.get("status"))
            if isinstance(status, str) and status.upper() in {"SOLVED", "NOT_SOLVED", "INVALID"}:
                return status.upper() == "SOLVED"
    return None


def failed_of(record: Mapping[str, Any]) -> bool:
    """True for an attempt that could not be scored: an `error` and no success (a `score` error line)."""
    return success_of(record) is None and record.get("error") not in (None, "", {})


def task_id_problem(record: Mapping[str, Any]) -> str | None:
    """Why a record's task id cannot be counted (missing, null, empty), or None when it can."""
    task_id = record.get("task_id")
    if not isinstance(task_id, str | int) or isinstance(task_id, bool) or not str(task_id).strip():
        return f"task_id must be a task id, got {task_id!r}"
    return None


def readable_records(lines: Iterable[str]) -> tuple[list[dict[str, Any]], list[tuple[int, str]]]:
    """The countable records of JSONL lines, and (line number, why) for each line that is not one.

    Not countable: a line that is not a JSON object, one without a task id, one with neither a success, an
    error, a completion nor attempts. Blank lines are skipped; line numbers count from 1.
    """
    records, bad = [], []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError as exc:
            bad.append((number, f"not JSON ({exc})"))
            continue
        if not isinstance(record, dict):
            bad.append((number, f"not a JSON object ({type(record).__name__})"))
            continue
        problem = task_id_problem(record)
        if problem is None and success_of(record) is None and not failed_of(record) and not (
            "completion" in record or "attempts" in record
        ):
            problem = "no success, error, completion or attempts"
        if problem:
            bad.append((number, problem))
        else:
            records.append(record)
    return records, bad


def check_task_ids(records: Sequence[Mapping[str, Any]]) -> None:
    """Raise ValueError naming the first record whose task id is missing, null or empty."""
    for number, record in enumerate(records, start=1):
        problem = task_id_problem(record)
        if problem:
            raise ValueError(f"record {number}: {problem}: {str(record)[:200]}")


def pass_at_k(records: Iterable[Mapping[str, Any]], ks: Sequence[int] = DEFAULT_KS) -> list[PassAtK]:
    """Pass@k per environment.

    Each record is one attempt: `task_id`, `env` (default phyre), a success (see `success_of`), and
    optionally `tool` (Virtual Tools) and `attempt` (order; file order otherwise). A task's solving
    attempt is the first successful attempt of each tool, minimised over its tools. An attempt that
    could not be scored (`error`, see `failed_of`) is a failed attempt, and is counted in `errors`.

    Raises:
        ValueError: A record has no task id, or neither a success nor an error.
    """
    records = list(records)
    check_task_ids(records)
    attempts: dict[str, dict[str, dict[Any, list[tuple[float, int, bool]]]]] = defaultdict(
        lambda: defaultdict(lambda: defaultdict(list))
    )
    errors: dict[str, int] = defaultdict(int)
    for order, record in enumerate(records):
        success = success_of(record)
        env = str(record.get("env", DEFAULT_ENV))
        if success is None:
            if not failed_of(record):
                raise ValueError(f"record {order + 1} has neither a success nor an error: {str(record)[:200]}")
            errors[env] += 1
            success = False
        rank = float(record["attempt"]) if record.get("attempt") is not None else math.inf
        attempts[env][str(record["task_id"])][record.get("tool")].append((rank, order, success))
    out = []
    for env in sorted(attempts):
        solved_at, samples, fewest = [], 0, math.inf
        for tools in attempts[env].values():
            best = math.inf
            for tries in tools.values():
                tries.sort()
                samples += len(tries)
                fewest = min(fewest, len(tries))
                first = next((i + 1 for i, (_, _, ok) in enumerate(tries) if ok), math.inf)
                best = min(best, first)
            solved_at.append(best)
        n = len(solved_at)
        out.append(
            PassAtK(
                env=env,
                tasks=n,
                samples=samples,
                min_attempts=int(fewest),
                pass_at={k: sum(a <= k for a in solved_at) / n for k in ks},
                errors=errors[env],
            )
        )
    return out


def table(results: Sequence[PassAtK]) -> str:
    """The results as a fixed-width table, in percent as in the paper (and as `--json` prints them)."""
    ks = sorted({k for r in results for k in r.pass_at})
    head = f"{'env':<10}{'tasks':>7}{'samples':>9}{'errors':>8}" + "".join(f"{f'Pass@{k} %':>11}" for k in ks)
    rows = [head]
    for r in results:
        percent = r.percent()
        rows.append(
            f"{r.env:<10}{r.tasks:>7}{r.samples:>9}{r.errors:>8}" + "".join(f"{percent[k]:>11.2f}" for k in ks)
        )
        if r.errors:
            rows.append(f"  note: {r.errors} attempts could not be scored (error lines); counted as failed")
        if r.min_attempts < max(ks):
            rows.append(
                f"  note: some task has only {r.min_attempts} attempts; Pass@k for k > {r.min_attempts} "
                "counts the missing attempts as failures"
            )
    return "\n".join(rows)

