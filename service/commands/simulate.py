"""`vaora simulate`: run a JSONL file of actions through the simulator, in parallel."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from tqdm import tqdm

import sim
from sim.errors import SimError

CHUNK = 64  # lines per task sent to a worker: amortises pickling


def simulate_line(line: str) -> dict[str, Any]:
    """One input line -> one output record: the input plus the outcome, or an `error` field."""
    try:
        item = json.loads(line)
    except json.JSONDecodeError as exc:
        return {"input": line.rstrip("\n")[:200], "error": {"field": "line", "message": f"not JSON: {exc}"}}
    if not isinstance(item, dict):
        return {"input": item, "error": {"field": "line", "message": "each line must be a JSON object"}}
    try:
        env = sim.get(item.get("env", "phyre"))
        if "task_id" not in item or "action" not in item:
            missing = "task_id" if "task_id" not in item else "action"
            raise SimError(f"missing field {missing!r}", field=missing)
        space = item.get("action_space", env.action_spaces[0])
        outcome = env.simulate(item["task_id"], item["action"], space, tool=item.get("tool"))
    except SimError as exc:
        return {**item, "error": {"field": exc.field, "message": str(exc)}}
    data = outcome.to_dict()
    return {
        **item,
        "status": data["action_status"],
        "invalid_reason": data["invalid_reason"],
        "steps": data["steps"],
        "first_contact_index": data["first_contact_index"],
        "outcome": data,
    }


def _chunk_worker(lines: list[str]) -> list[dict[str, Any]]:
    return [simulate_line(line) for line in lines]


def _chunks(stream: Any) -> Iterator[list[str]]:
    chunk: list[str] = []
    for line in stream:
        if line.strip():
            chunk.append(line)
            if len(chunk) == CHUNK:
                yield chunk
                chunk = []
    if chunk:
        yield chunk


def run(args: argparse.Namespace) -> int:
    """Simulate every line of --input into --output, in input order."""
    source = sys.stdin if args.input == "-" else open(args.input, encoding="utf-8")
    sink = sys.stdout if args.output == "-" else open(args.output, "w", encoding="utf-8")
    errors = done = 0
    with source, sink, tqdm(unit="action", disable=args.quiet or args.output == "-") as bar:
        if args.workers <= 1:
            results: Iterator[list[dict[str, Any]]] = map(_chunk_worker, _chunks(source))
            pool = None
        else:
            pool = ProcessPoolExecutor(max_workers=args.workers)
            results = pool.map(_chunk_worker, _chunks(source))
        try:
            for records in results:
                for record in records:
                    errors += "error" in record
                    sink.write(json.dumps(record) + "\n")
                done += len(records)
                bar.update(len(records))
        finally:
            if pool is not None:
                pool.shutdown()
    print(f"simulated {done} lines, {errors} with errors", file=sys.stderr)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `vaora simulate`."""
    parser = subparsers.add_parser(
        "simulate", help="simulate a JSONL file of actions",
        description='Input lines: {"env": "phyre", "task_id": "00000:000", "action": [x, y, r], '
                    '"action_space": "normalized" | "pixel"}. A bad line gets an "error" field.',
    )
    parser.add_argument("--input", required=True, help="JSONL file of actions ('-' for stdin)")
    parser.add_argument("--output", required=True, help="JSONL file of results ('-' for stdout)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)
