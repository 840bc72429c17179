"""`vaora reward`: score a JSONL file of completions without a server (the simulate command's twin)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from typing import Any

CHUNK_LINES = 256  # lines read and submitted to the pool at once


def _line_job(line: str, settings: Any) -> Any:
    """One input line -> a RewardJob, or the ItemError of the line."""
    from pydantic import ValidationError

    from service.errors import from_validation_errors, item_error
    from service.schemas import RewardItemIn

    try:
        data = json.loads(line, parse_constant=lambda name: float("nan"))
    except ValueError as exc:
        return item_error("invalid_json", "line", f"line is not JSON: {exc}")
    try:
        return RewardItemIn.model_validate(data).to_job(settings)
    except ValidationError as exc:
        return from_validation_errors(exc.errors(include_url=False, include_context=False))


def _chunks(stream: Any) -> Iterator[list[str]]:
    chunk: list[str] = []
    for line in stream:
        if line.strip():
            chunk.append(line)
            if len(chunk) == CHUNK_LINES:
                yield chunk
                chunk = []
    if chunk:
        yield chunk


def _record(line: str, result: Any) -> dict[str, Any]:
    from service.errors import ItemError

    try:
        base = json.loads(line)
    except ValueError:
        base = {"input": line.rstrip("\n")[:200]}
    if not isinstance(base, dict):
        base = {"input": base}
    base.pop("completion", None)  # the output is the breakdown; the text is in the input file
    if isinstance(result, ItemError):
        return {**base, "error": result.to_dict()}
    return {**base, "reward": result.value}


def run(args: argparse.Namespace) -> int:
    """Score every line of --input into --output, in input order, on a worker pool."""
    from tqdm import tqdm

    from service.app import build_pool
    from service.errors import ItemError
    from service.settings import Settings

    overrides: dict[str, Any] = {"expert": args.expert} if args.expert else {}
    if args.workers:
        overrides["workers"] = args.workers
    settings = Settings(**overrides)
    pool = build_pool(settings)
    pool.start()
    source = sys.stdin if args.input == "-" else open(args.input, encoding="utf-8")
    sink = sys.stdout if args.output == "-" else open(args.output, "w", encoding="utf-8")
    done = errors = 0
    try:
        with source, sink, tqdm(unit="completion", disable=args.quiet or args.output == "-") as bar:
            for lines in _chunks(source):
                jobs = [_line_job(line, settings) for line in lines]
                runnable = [j for j in jobs if not isinstance(j, ItemError)]
                results = iter(pool.submit(runnable, [(j.env, j.task_id or "") for j in runnable]).result())
                for line, job in zip(lines, jobs, strict=True):
                    result = job if isinstance(job, ItemError) else next(results)
                    errors += isinstance(result, ItemError)
                    sink.write(json.dumps(_record(line, result)) + "\n")
                done += len(lines)
                bar.update(len(lines))
    finally:
        pool.close()
    print(f"scored {done} lines, {errors} with errors", file=sys.stderr)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `vaora reward`."""
    parser = subparsers.add_parser(
        "reward",
        help="score a JSONL file of completions (no server)",
        description='Input lines: {"env": "phyre", "task_id": "00000:000", "completion": "...", '
        '"expert"?: "dqn"|"mc"|"sim"|"none", "config"?: {...}} or {"outcome": {...}, '
        '"completion": "..."}. Output lines: the input without the completion, plus "reward" '
        '(the /reward breakdown) or "error". A bad line gets an error; the run goes on.',
    )
    parser.add_argument("--input", required=True, help="JSONL file of completions ('-' for stdin)")
    parser.add_argument("--output", required=True, help="JSONL file of breakdowns ('-' for stdout)")
    parser.add_argument("--workers", type=int, default=0, help="worker processes (default: one per core)")
    parser.add_argument(
        "--expert",
        choices=("dqn", "mc", "sim", "none"),
        default=None,
        help="expert for lines that name none (default VAORA_EXPERT, dqn)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)
