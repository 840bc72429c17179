"""Pass@k from k sampled attempts per task, as in the paper (Virtual Tools: fewest attempts over tools)."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["DEFAULT_KS", "PassAtK", "pass_at_k", "success_of", "table"]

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
        pass_at: k → fraction of tasks solved within k attempts.
    """

    env: str
    tasks: int
    samples: int
    min_attempts: int
    pass_at: Mapping[int, float]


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


def pass_at_k(records: Iterable[Mapping[str, Any]], ks: Sequence[int] = DEFAULT_KS) -> list[PassAtK]:
    """Pass@k per environment.

    Each record is one attempt: `task_id`, `env` (default phyre), a success (see `success_of`), and
    optionally `tool` (Virtual Tools) and `attempt` (order; file order otherwise). A task's solving
    attempt is the first successful attempt of each tool, minimised over its tools.

    Raises:
        ValueError: A record has no task id or no success.
    """
    attempts: dict[str, dict[str, dict[Any, list[tuple[float, int, bool]]]]] = defaultdict(
        lambda: defaultdict(lambda: defaultdict(list))
    )
    for order, record in enumerate(records):
        success = success_of(record)
        if "task_id" not in record or success is None:
            raise ValueError(f"record {order + 1} needs task_id and a success: {str(record)[:200]}")
        env = str(record.get("env", DEFAULT_ENV))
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
            )
        )
    return out


def table(results: Sequence[PassAtK]) -> str:
    """The results as a fixed-width table, percentages as in the paper."""
    ks = sorted({k for r in results for k in r.pass_at})
    head = f"{'env':<10}{'tasks':>7}{'samples':>9}" + "".join(f"{f'Pass@{k}':>9}" for k in ks)
    rows = [head]
    for r in results:
        rows.append(
            f"{r.env:<10}{r.tasks:>7}{r.samples:>9}" + "".join(f"{100 * r.pass_at[k]:>9.2f}" for k in ks)
        )
        if r.min_attempts < max(ks):
            rows.append(
                f"  note: some task has only {r.min_attempts} attempts; Pass@k for k > {r.min_attempts} "
                "counts the missing attempts as failures"
            )
    return "\n".join(rows)
