"""The `score` batch job: completions.jsonl → scored.jsonl through the service, resumable, in input order."""

from __future__ import annotations

import asyncio
import difflib
import json
import math
import re
import time
from collections import Counter, deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._config import RetryPolicy
from ._failures import is_outage
from ._progress import Progress
from .client import AsyncClient
from .errors import ItemError, VaoraError
from .models import COMPONENTS, OutcomeRewardItem, RewardItem
from .resume import RunRecord, check_flags, open_output

__all__ = [
    "BadLine",
    "ComponentStats",
    "ScoreJob",
    "ScoreSummary",
    "item_from_record",
    "score_file",
]

DEFAULT_ENV = "phyre"  # for input lines without an `env`
COMMAND = "vaora-client score"  # as recorded beside an output (resume.py)
# The server's defaults that change a score of a line that names none (GET /limits): part of what made
# an output, so a resume against a server restarted with other defaults is refused.
SERVER_DEFAULTS = ("expert", "expert_split", "reward", "mc_k", "mc_sigma", "hybrid_k", "hybrid_prior")
ITEM_FIELDS = ("env", "task_id", "completion", "outcome", "expert", "expert_split", "reward", "config")
REQUEST_PATH = re.compile(r"\bitems\.\d+\.")  # `items.39.` of a field named within one request


class BadLine(ValueError):
    """An input line that is not a reward item; `field` names the field at fault."""

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


@dataclass(frozen=True, slots=True)
class ScoreJob:
    """What to score and how.

    Args:
        input: JSONL, one `{env?, task_id, completion, expert?, config?}` or `{outcome, completion}` per line.
        output: JSONL written in input order: the input line plus `reward` (the breakdown) or `error`.
        url: Service URL.
        concurrency: Batch requests in flight.
        batch_size: Lines per request.
        expert: Default expert for lines without one.
        reward: Default reward preset for lines without one (`vaora`, `eg`, ...).
        expert_split: Default shipped expert split for lines without one (`full`, `cross1`, ...).
        progress: Show a progress bar.
        retry: Retry policy of each batch request (default: the outage policy, `$VAORA_RETRY_TOTAL_S`).
        resume: Keep the lines already in `output` (it must have been made from the same input bytes and
            settings, else `ResumeError`) and score the rest.
        overwrite: Start `output` again. With neither, an `output` that has lines is refused.
    """

    input: Path
    output: Path
    url: str | None = None
    concurrency: int = 8
    batch_size: int = 64
    expert: str | None = None
    reward: str | None = None
    progress: bool = True
    retry: RetryPolicy | None = None
    expert_split: str | None = None
    resume: bool = False
    overwrite: bool = False

    def settings(self, server: Mapping[str, Any]) -> dict[str, Any]:
        """Every setting that changes a result: this job's defaults and the server's (`server.*`)."""
        return {
            "expert": self.expert,
            "expert_split": self.expert_split,
            "reward": self.reward,
            **{f"server.{name}": server.get(name) for name in SERVER_DEFAULTS},
        }


@dataclass(slots=True)
class ComponentStats:
    """Running count, sum, min and max of one component."""

    n: int = 0
    total: float = 0.0
    low: float = math.inf
    high: float = -math.inf

    def add(self, value: float) -> None:
        """Count one value."""
        self.n += 1
        self.total += value
        self.low, self.high = min(self.low, value), max(self.high, value)

    @property
    def mean(self) -> float:
        """The mean (nan when empty)."""
        return self.total / self.n if self.n else math.nan


@dataclass(slots=True)
class ScoreSummary:
    """What a run did: lines in all, resumed, scored now, failed, and per-component stats over the file."""

    lines: int = 0
    resumed: int = 0
    scored: int = 0
    failed: int = 0
    elapsed_s: float = 0.0
    stopped: str | None = None
    components: dict[str, ComponentStats] = field(
        default_factory=lambda: {c: ComponentStats() for c in COMPONENTS}
    )
    error_codes: Counter[str] = field(default_factory=Counter)

    def add(self, record: Mapping[str, Any]) -> None:
        """Count one output record."""
        reward = record.get("reward")
        if not isinstance(reward, Mapping):
            self.failed += 1
            error = record.get("error")
            self.error_codes[str(error.get("code") if isinstance(error, Mapping) else "error")] += 1
            return
        for name, stats in self.components.items():
            value = reward.get(name)
            if isinstance(value, bool | int | float):
                stats.add(float(value))

    def table(self) -> str:
        """The summary as a fixed-width table."""
        rows = [f"{'component':<12}{'n':>8}{'mean':>10}{'min':>10}{'max':>10}"]
        for name, s in self.components.items():
            if s.n:
                rows.append(f"{name:<12}{s.n:>8}{s.mean:>10.4f}{s.low:>10.4f}{s.high:>10.4f}")
        rate = self.scored / self.elapsed_s if self.elapsed_s else 0.0
        rows.append(
            f"lines {self.lines}  resumed {self.resumed}  scored now {self.scored}  errors {self.failed}  "
            f"{self.elapsed_s:.1f}s  {rate:.1f} lines/s"
        )
        if self.error_codes:
            rows.append("errors by code: " + ", ".join(f"{c} {n}" for c, n in self.error_codes.most_common()))
        if self.stopped:
            rows.append(f"STOPPED EARLY (the service failed; rerun with --resume to continue): {self.stopped}")
        return "\n".join(rows)


def _field(record: Mapping[str, Any], name: str) -> Any:
    """`record[name]`; a missing field names the line's key it is probably misspelt as."""
    if name in record:
        return record[name]
    unknown = [k for k in record if isinstance(k, str) and k not in ITEM_FIELDS]
    close = difflib.get_close_matches(name, unknown, n=1, cutoff=0.6)
    hint = f"; the line has {close[0]!r}: did you mean {name!r}?" if close else ""
    raise BadLine(f"{name}: missing{hint}", name)


def _check_misspelt(record: Mapping[str, Any]) -> None:
    """Refuse a key that is a near miss of an item field the line lacks (`expert_splt`): sent as it is, it
    would be kept and silently ignored, and the line scored with the default instead."""
    for key in record:
        if isinstance(key, str) and key not in ITEM_FIELDS:
            close = difflib.get_close_matches(key, [f for f in ITEM_FIELDS if f not in record], n=1, cutoff=0.8)
            if close:
                raise BadLine(f"{key}: unknown field; did you mean {close[0]!r}?", key)


def item_from_record(
    record: Mapping[str, Any], expert: str | None, reward: str | None = None, expert_split: str | None = None
) -> RewardItem | OutcomeRewardItem:
    """The reward item of one input line; raises `BadLine` (a ValueError) naming the field at fault.

    A string `reward` on the line is its preset (an object there is a breakdown a run wrote; ignored).
    """
    _check_misspelt(record)
    completion = _field(record, "completion")
    if not isinstance(completion, str):
        raise BadLine(f"completion: must be a string, got {type(completion).__name__}", "completion")
    preset = record.get("reward")
    preset = preset if isinstance(preset, str) else reward
    if "outcome" in record:
        return OutcomeRewardItem(
            outcome=record["outcome"], completion=completion, config=record.get("config"), reward=preset
        )
    task_id = _field(record, "task_id")
    if not isinstance(task_id, str | int) or isinstance(task_id, bool) or not str(task_id).strip():
        raise BadLine(f"task_id: must be a task id string, got {task_id!r}", "task_id")
    return RewardItem(
        env=str(record.get("env", DEFAULT_ENV)),
        task_id=str(task_id),
        completion=completion,
        expert=record.get("expert", expert),
        config=record.get("config"),
        expert_split=record.get("expert_split", expert_split),
        reward=preset,
    )


def line_error(line: int, code: str, message: str, field: str | None, item_id: str | None = None) -> dict:
    """The `error` object of an output line: the server's code and message, the input line's number."""
    return {"code": code, "message": f"line {line}: {message}", "field": field, "line": line, "item_id": item_id}


def _in_line_terms(error: ItemError, line: int) -> dict:
    """A server's item error, named by input line instead of the item's place in its request."""
    field_name = REQUEST_PATH.sub("", error.field, count=1) if error.field else error.field
    return line_error(line, error.code or "error", REQUEST_PATH.sub("", error.message), field_name, error.item_id)


def _lines(path: Path, skip: int) -> Iterator[tuple[int, str]]:
    """Non-blank lines with their 0-based line numbers, after the first `skip` non-blank ones."""
    seen = 0
    with path.open(encoding="utf-8") as f:
        for number, line in enumerate(f):
            if not line.strip():
                continue
            seen += 1
            if seen > skip:
                yield number, line


def _chunks(lines: Iterator[tuple[int, str]], size: int) -> Iterator[list[tuple[int, str]]]:
    chunk: list[tuple[int, str]] = []
    for entry in lines:
        chunk.append(entry)
        if len(chunk) == size:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


async def _score_chunk(client: AsyncClient, chunk: list[tuple[int, str]], job: ScoreJob) -> list[dict]:
    records: list[dict[str, Any]] = []
    items, where = [], []
    for number, line in chunk:
        record: dict[str, Any] = {}
        try:
            record = json.loads(line)
            if not isinstance(record, dict):
                raise BadLine(f"a line must be a JSON object, got {type(record).__name__}", "line")
            items.append(item_from_record(record, job.expert, job.reward, job.expert_split))
            where.append((len(records), number + 1))
        except BadLine as exc:
            record = {**record, "error": line_error(number + 1, "bad_input", str(exc), exc.field)}
        except ValueError as exc:  # not JSON
            record = {
                "input": line.rstrip("\n")[:200],
                "error": line_error(number + 1, "invalid_json", f"not JSON: {exc}", "line"),
            }
        records.append(record)
    results = await client.reward_batch(items) if items else []
    for (position, line_number), result in zip(where, results, strict=True):
        if isinstance(result, ItemError):
            records[position]["error"] = _in_line_terms(result, line_number)
        else:
            records[position]["reward"] = result.to_dict()
    return records


def _count_lines(path: Path) -> int:
    with path.open("rb") as f:
        return sum(1 for line in f if line.strip())


async def score_file(job: ScoreJob) -> ScoreSummary:
    """Score `job.input` into `job.output` (`job.resume`: after the lines already there).

    A request that fails after its retries on an outage stops the run (what came before it is kept; rerun
    with `resume`). Any other refusal of a whole request (a wrong key, an unknown expert) is raised. Lines
    the service rejects get an `error` and the run goes on.

    Raises:
        ResumeError: The output exists and neither `resume` nor `overwrite`, or it was made by another run.
        VaoraError: The service refused the requests (not an outage), or could not be reached at all.
    """
    started = time.monotonic()
    check_flags(job.output, resume=job.resume, overwrite=job.overwrite)
    summary = ScoreSummary()
    pending: deque[asyncio.Task[list[dict]]] = deque()
    async with AsyncClient(
        job.url, max_concurrency=job.concurrency, max_batch_size=job.batch_size, retry=job.retry
    ) as client:
        server = (await client.limits()).raw
        record = RunRecord(COMMAND, job.input, job.settings(server))
        summary.resumed = open_output(job.output, record, resume=job.resume, overwrite=job.overwrite)
        with job.output.open("rb") as kept:
            for raw in kept:
                summary.add(json.loads(raw))
        summary.lines = _count_lines(job.input)
        progress = Progress(summary.lines, initial=summary.resumed, label="lines", enabled=job.progress)
        with job.output.open("a", encoding="utf-8") as out:

            def write(records: list[dict]) -> None:
                for record in records:
                    out.write(json.dumps(record, ensure_ascii=False) + "\n")
                    summary.add(record)
                out.flush()
                summary.scored += len(records)
                progress.update(len(records))

            try:
                for chunk in _chunks(_lines(job.input, summary.resumed), job.batch_size):
                    pending.append(asyncio.create_task(_score_chunk(client, chunk, job)))
                    while len(pending) >= job.concurrency:
                        write(await pending.popleft())
                while pending:
                    write(await pending.popleft())
            except VaoraError as exc:
                for task in pending:
                    task.cancel()
                await asyncio.gather(*pending, return_exceptions=True)
                if not is_outage(exc):
                    raise
                summary.stopped = str(exc)
            finally:
                progress.close()
    summary.elapsed_s = time.monotonic() - started
    return summary
