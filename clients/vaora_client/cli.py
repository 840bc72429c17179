"""`vaora-client`: score, dataset and passk from the command line."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from ._config import RETRY_TOTAL_ENV_VAR, URL_ENV_VAR, RetryPolicy, url_from_env
from .client import AsyncClient, Client
from .datasets import FORMATS, build_dataset
from .errors import ItemError, VaoraError
from .models import REWARD_PRESETS
from .passk import DEFAULT_KS, check_task_ids, failed_of, pass_at_k, success_of, table
from .score import ScoreJob, item_from_record, score_file

EXIT_STOPPED = 3  # score stopped early on a failing service; rerun to resume


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vaora-client", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    url_help = f"service URL (default ${URL_ENV_VAR} or http://127.0.0.1:8000)"

    score = sub.add_parser("score", help="score completions.jsonl into scored.jsonl (resumable)")
    score.add_argument("--url", help=url_help)
    score.add_argument("--input", required=True, type=Path)
    score.add_argument("--output", required=True, type=Path)
    score.add_argument("--concurrency", type=int, default=8, help="batch requests in flight (default 8)")
    score.add_argument("--batch-size", type=int, default=64, help="lines per request (default 64)")
    score.add_argument("--expert", choices=["dqn", "mc", "hybrid", "sim", "none"], help="expert for lines without one")
    score.add_argument("--reward", choices=REWARD_PRESETS, help="reward preset for lines without one")
    score.add_argument(
        "--max-attempts",
        type=int,
        help=f"attempts per request before stopping (default: no cap; ${RETRY_TOTAL_ENV_VAR} "
        "seconds, 600 when unset, bound every request)",
    )
    score.add_argument("--no-progress", action="store_true")

    data = sub.add_parser("dataset", help="build training prompts: parquet for verl, a HF dataset for TRL")
    data.add_argument("--url", help=url_help)
    data.add_argument("--env", required=True)
    data.add_argument(
        "--split",
        help="split name (GET /tasks lists them); a paper split without a side (cross1) writes both "
        "its -train and -test sides",
    )
    data.add_argument("--out", required=True, type=Path)
    data.add_argument("--format", default=",".join(FORMATS), help="comma list of verl,trl (default both)")
    data.add_argument("--limit", type=int, help="first N tasks only")

    passk = sub.add_parser("passk", help="Pass@k of sampled attempts per task")
    passk.add_argument(
        "--input", required=True, type=Path, help="JSONL: task_id, env?, tool?, attempt?, success"
    )
    passk.add_argument("--k", default=",".join(map(str, DEFAULT_KS)), help="comma list (default 1,3,5)")
    passk.add_argument(
        "--url", help="score lines that carry a completion but no success through this service"
    )
    passk.add_argument("--expert", choices=["dqn", "mc", "hybrid", "sim", "none"], help="expert when scoring lines")
    passk.add_argument("--reward", choices=REWARD_PRESETS, help="reward preset when scoring lines")
    passk.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return parser


def _read_jsonl(path: Path) -> list[dict]:
    with path.open(encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def _passk(args: argparse.Namespace) -> int:
    records = _read_jsonl(args.input)
    check_task_ids(records)
    unscored = [
        i for i, r in enumerate(records) if success_of(r) is None and not failed_of(r) and "completion" in r
    ]
    if unscored:
        if not args.url:
            print(
                f"{len(unscored)} lines have a completion but no success: pass --url to score them",
                file=sys.stderr,
            )
            return 2
        with Client(url_from_env(args.url)) as client:
            results = client.reward_batch(
                [item_from_record(records[i], args.expert, args.reward) for i in unscored]
            )
        for i, result in zip(unscored, results, strict=True):
            if isinstance(result, ItemError):
                records[i]["error"] = result.to_dict()  # a failed attempt, reported in `errors`
            else:
                records[i]["success"] = result.success
    ks = tuple(int(k) for k in args.k.split(","))
    results = pass_at_k(records, ks)
    if args.json:
        print(
            json.dumps(
                [
                    {
                        "env": r.env,
                        "tasks": r.tasks,
                        "samples": r.samples,
                        "min_attempts": r.min_attempts,
                        "errors": r.errors,
                        "pass_at_percent": {str(k): v for k, v in r.percent().items()},
                    }
                    for r in results
                ]
            )
        )
    else:
        print(table(results))
    return 0


async def _dataset(args: argparse.Namespace) -> int:
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    async with AsyncClient(url_from_env(args.url)) as client:
        summary = await build_dataset(client, args.env, args.split, args.out, formats, args.limit)
    print(f"{summary.rows} prompts written: " + ", ".join(summary.paths))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 error, 2 usage, 3 score stopped early)."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "score":
            job = ScoreJob(
                input=args.input,
                output=args.output,
                url=url_from_env(args.url),
                concurrency=args.concurrency,
                batch_size=args.batch_size,
                expert=args.expert,
                reward=args.reward,
                progress=not args.no_progress,
                retry=RetryPolicy(max_attempts=args.max_attempts),
            )
            summary = asyncio.run(score_file(job))
            print(summary.table())
            return EXIT_STOPPED if summary.stopped else 0
        if args.command == "dataset":
            return asyncio.run(_dataset(args))
        return _passk(args)
    except (VaoraError, ValueError, OSError) as exc:
        print(f"vaora-client {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
