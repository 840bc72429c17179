"""`vaora simulate`: run a JSONL file of actions (`/simulate` items) through the same pool as `vaora reward`."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from service.commands.jsonl import add_batch_flags, echo, line_job, prepare_output, run_lines, summary
from service.commands.resume import ResumeError


def _record(line: str, result: Any) -> dict[str, Any]:
    data = result.data
    return {
        **echo(line),
        "status": data["action_status"],
        "invalid_reason": data["invalid_reason"],
        "steps": data["steps"],
        "first_contact_index": data["first_contact_index"],
        "outcome": result.value,  # the worker's encoding, written as it is
    }


def run(args: argparse.Namespace) -> int:
    """Simulate every line of --input into --output, in input order."""
    if args.ray is not None and args.workers:
        print("--workers sizes the local pool; with --ray every CPU of the cluster works", file=sys.stderr)
        return 2
    from service.http.schemas import SimulateItemIn
    from service.settings import Settings
    from service.work import SimulateJob

    settings = Settings(**({"workers": args.workers} if args.workers else {}))

    def job(item: SimulateItemIn) -> SimulateJob:
        return SimulateJob(item.env, item.task_id, tuple(item.action), item.action_space, item.tool)

    try:
        skip = prepare_output(args, "vaora simulate", {})  # an outcome depends on the line alone
    except ResumeError as exc:
        print(f"vaora simulate: {exc}", file=sys.stderr)
        return 2
    done, errors, kept = run_lines(args, settings, lambda line: line_job(line, SimulateItemIn, job), _record,
                                   "action", expert=False, skip=skip)
    print(summary("simulated", done, errors, kept), file=sys.stderr)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `vaora simulate`."""
    parser = subparsers.add_parser(
        "simulate", help="simulate a JSONL file of actions",
        description='Input lines: /simulate items, {"env": "phyre", "task_id": "00000:000", "action": '
                    '[x, y, r], "action_space": "normalized" | "pixel"}, plus an optional "id" echoed back. '
                    'A bad line gets an "error" object (code, field, message, status); the run goes on.',
    )
    parser.add_argument("--input", required=True, help="JSONL file of actions ('-' for stdin)")
    parser.add_argument("--output", required=True, help="JSONL file of results ('-' for stdout)")
    parser.add_argument("--workers", type=int, default=0, help="worker processes (default: one per core)")
    add_batch_flags(parser)
    parser.set_defaults(func=run)
