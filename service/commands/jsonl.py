"""What `vaora reward` and `vaora simulate` share: JSONL lines -> jobs at the edge -> the pool -> records.

Each line is one `/reward` or `/simulate` item, read as strictly as over HTTP; a line may also carry an
`id` (any JSON value), echoed in its record. A bad line gets the error object of the HTTP API; the run
goes on.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import orjson

from service.errors import ItemError, item_error

_LONG_DIGITS = re.compile(r"\d{19}")  # an integer past 64 bits may be in the line
CHUNK_LINES = 256  # lines read and submitted to the pool at once
PASSTHROUGH = "id"  # the one key a line may add to the item's: echoed, never read


def line_job(line: str, model: type, to_job: Callable[[Any], Any]) -> Any:
    """One input line -> its job, or the ItemError of the line."""
    from service.http.strict import validate

    try:
        data = loads(line)
    except ValueError as exc:
        return item_error("invalid_json", "line", f"line is not JSON: {exc}")
    if not isinstance(data, dict):
        return item_error("invalid", "line", "line: must be a JSON object")
    data.pop(PASSTHROUGH, None)
    item = validate(model, data)
    return item if isinstance(item, ItemError) else to_job(item)


def loads(line: str) -> Any:
    """A line's JSON value: orjson for what it reads as `json` does, else `json` (NaN and Infinity read as
    NaN, so the item's validation names the field; its error messages; integers of 19 digits or more,
    which orjson would read as floats).

    Raises:
        ValueError: not JSON.
    """
    if _LONG_DIGITS.search(line) is None:
        try:
            return orjson.loads(line)
        except orjson.JSONDecodeError:
            pass
    return json.loads(line, parse_constant=lambda name: float("nan"))


def dumps(record: dict[str, Any]) -> str:
    """One output line: the record as compact JSON (a worker's `Encoded` values embedded as they are)."""
    from service.work.jobs import JSON_OPTIONS, Encoded

    def fragment(obj: Any) -> Any:
        if isinstance(obj, Encoded):
            return orjson.Fragment(obj.raw)
        raise TypeError(f"{type(obj).__name__} is not JSON")

    return orjson.dumps(record, default=fragment, option=JSON_OPTIONS | orjson.OPT_PASSTHROUGH_DATACLASS | orjson.OPT_APPEND_NEWLINE).decode()


def chunks(stream: Any) -> Iterator[list[str]]:
    """Non-blank lines in chunks of CHUNK_LINES."""
    chunk: list[str] = []
    for line in stream:
        if line.strip():
            chunk.append(line)
            if len(chunk) == CHUNK_LINES:
                yield chunk
                chunk = []
    if chunk:
        yield chunk


def echo(line: str) -> dict[str, Any]:
    """The fields of a line that its record repeats (all but `completion`, which can be long)."""
    try:
        base = loads(line)
    except ValueError:
        base = {"input": line.rstrip("\n")[:200]}
    if not isinstance(base, dict):
        base = {"input": base}
    base.pop("completion", None)
    return base


def add_batch_flags(parser: argparse.ArgumentParser) -> None:
    """`--ray [ADDRESS]`, `--resume` / `--overwrite` and `--quiet`, shared by `vaora reward` and `vaora simulate`
    (the same words as `vaora-client score`)."""
    parser.add_argument(
        "--ray", nargs="?", const="", default=None, metavar="ADDRESS",
        help="run on a Ray cluster (needs vaora-service[ray]): 'local' starts one here, 'auto' or "
        "HOST:PORT joins one; bare --ray: RAY_ADDRESS, else a running cluster, else a new local one",
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--resume", action="store_true",
        help="keep the lines already in --output and answer only the lines after them; refused unless it "
        "was made from the same input bytes and settings (recorded beside it in OUTPUT.run.json)",
    )
    mode.add_argument("--overwrite", action="store_true", help="start --output again")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def prepare_output(args: Any, command: str, result_settings: dict[str, Any]) -> int:
    """Check --resume / --overwrite against --output and its record; the input lines to skip.

    Raises:
        ResumeError: the output has lines and neither flag, or it was made by another input or settings.
    """
    from service.commands.resume import ResumeError, open_output, run_record

    if args.output == "-":
        return 0
    output = Path(args.output)
    if args.input == "-":
        if args.resume:
            raise ResumeError("--resume needs --input to be a file (stdin cannot be checked against the record)")
        from service.commands.resume import check_flags

        check_flags(output, resume=False, overwrite=args.overwrite)
        output.write_bytes(b"")
        return 0
    record = run_record(command, Path(args.input), result_settings)
    return open_output(output, record, resume=args.resume, overwrite=args.overwrite)


def run_lines(
    args: Any,
    settings: Any,
    make_job: Callable[[str], Any],
    record: Callable[[str, Any], dict[str, Any]],
    unit: str,
    expert: bool = True,
    skip: int = 0,
) -> tuple[int, Counter[str], int]:
    """Every line of --input into --output, in order: on the local pool, or on Ray with `--ray`.

    `expert`: the workers preload the learned expert (simulation alone does not need it). `skip`: lines
    already answered in --output (`prepare_output`), which stay; only the lines after them run. An error
    record keeps the line's fields, and its error names the input line number.
    Returns (lines answered now, errors by code, lines kept from before).
    """
    from tqdm import tqdm

    source = sys.stdin if args.input == "-" else open(args.input, encoding="utf-8")
    sink = sys.stdout if args.output == "-" else open(args.output, "a", encoding="utf-8")
    errors: Counter[str] = Counter()
    numbers: deque[int] = deque()  # input line numbers of the lines read and not yet emitted (in order)

    def numbered(stream: Iterable[str]) -> Iterator[str]:
        """The non-blank lines after the `skip` kept ones, their line numbers queued for `emit`."""
        seen = 0
        for number, line in enumerate(stream, start=1):
            if line.strip():
                seen += 1
                if seen > skip:
                    numbers.append(number)
                    yield line

    def emit(line: str, result: Any) -> None:
        number = numbers.popleft()
        if isinstance(result, ItemError):
            errors[result.code] += 1
            error = {**result.to_dict(), "line": number}
            error["message"] = f"line {number}: {error['message']}"
            out = {**echo(line), "error": error}
        else:
            out = record(line, result)
        sink.write(dumps(out))

    with source, sink, tqdm(unit=unit, disable=args.quiet or args.output == "-") as bar:
        lines = numbered(source)
        if args.ray is not None:
            done = _on_ray(args.ray, settings, lines, make_job, emit, bar, expert)
        else:
            done = _on_pool(settings, lines, make_job, emit, bar, expert)
    return done, errors, skip


def summary(verb: str, done: int, errors: Counter[str], kept: int) -> str:
    """The last line of a run: lines done, kept from before, errors by code."""
    resumed = f" (after {kept} already there)" if kept else ""
    by_code = f" ({', '.join(f'{code} {n}' for code, n in errors.most_common())})" if errors else ""
    return f"{verb} {done} lines{resumed}, {sum(errors.values())} with errors{by_code}"


def _key(job: Any) -> tuple[str, str]:
    return (job.env, job.task_id or "")


def _on_pool(settings: Any, lines: Iterable[str], make_job: Callable[[str], Any],
             emit: Callable[[str, Any], None], bar: Any, expert: bool) -> int:
    from service.http.pools import build_pool

    pool = build_pool(settings, expert=expert, tasks=False)
    pool.start()
    done = 0
    try:
        for chunk in chunks(lines):
            jobs = [make_job(line) for line in chunk]
            runnable = [j for j in jobs if not isinstance(j, ItemError)]
            results = iter(pool.submit(runnable, [_key(j) for j in runnable]).result())
            for line, job in zip(chunk, jobs, strict=True):
                emit(line, job if isinstance(job, ItemError) else next(results))
            done += len(chunk)
            bar.update(len(chunk))
    finally:
        pool.close()
    return done


def _on_ray(address: str, settings: Any, lines: Iterable[str], make_job: Callable[[str], Any],
            emit: Callable[[str, Any], None], bar: Any, expert: bool) -> int:
    """The same jobs on a Ray cluster (`service.pool.ray_batch`): same functions, same records, same order."""
    from service.http.pools import worker_spec
    from service.pool import ray_batch
    from service.work import init_worker, pool_error, prepare_chunk, run_job

    work = ray_batch.Work(run_job, pool_error, init_worker, (worker_spec(settings, expert),), prepare_chunk)
    return ray_batch.run_lines(lines, emit, to_job=make_job, is_job=lambda j: not isinstance(j, ItemError),
                               key=_key, work=work, address=address, bar=bar)
