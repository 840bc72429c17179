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
from .accuracy import CATEGORIES, accuracy_table, format_accuracy
from .datasets import FORMATS, build_dataset
from .errors import ItemError, VaoraError
from .models import REWARD_PRESETS
from .passk import DEFAULT_KS, PassAtK, check_task_ids, failed_of, pass_at_k, success_of, table
from .passk_feedback import episodes_of, feedback_pass_at_k, feedback_table, score_episodes
from .score import ScoreJob, item_from_record, score_file

EXIT_STOPPED = 3  # score stopped early on a failing service; rerun to resume
DEFAULT_K_ARG = ",".join(map(str, DEFAULT_KS))
MAX_ATTEMPTS = 16  # attempts per episode that POST /feedback takes (docs/api.md)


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
    passk.add_argument("--k", default=DEFAULT_K_ARG, help="comma list (default 1,3,5)")
    passk.add_argument(
        "--url", help="score lines that carry a completion but no success through this service"
    )
    passk.add_argument("--expert", choices=["dqn", "mc", "hybrid", "sim", "none"], help="expert when scoring lines")
    passk.add_argument("--reward", choices=REWARD_PRESETS, help="reward preset when scoring lines")
    passk.add_argument("--json", action="store_true", help="print JSON instead of a table")
    passk.add_argument(
        "--turns",
        type=int,
        help="K: --input is multi-turn episodes (task_id, env?, attempts) whose first K attempts are scored "
        "through /feedback (--url); Pass@k with feedback for k <= K",
    )
    passk.add_argument(
        "--independent",
        type=Path,
        help="with --turns: a file of independent attempts (the --input format without --turns), reported "
        "next to it",
    )
    acc = sub.add_parser("accuracy", help="CRAFT VQA accuracy per category and overall (the paper's table)")
    acc.add_argument("--input", required=True, type=Path,
                     help="JSONL: `score` output for env craft, or lines with task_id, category?, correct")
    acc.add_argument("--url", help="where to look up categories for lines without one")
    acc.add_argument("--method", default="model", help="the table's Method column")
    acc.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return parser


def _accuracy(args: argparse.Namespace) -> int:
    lines = _read_jsonl(args.input)
    categories = None
    if any(not line.get("category") for line in lines):
        with Client(url_from_env(args.url)) as client:
            categories = {t: c for c in CATEGORIES for t in client.tasks("craft", split=c)}
    rows = accuracy_table(lines, categories)
    if args.json:
        print(json.dumps([{"name": r.name, "questions": r.questions, "correct": r.correct,
                           "accuracy": r.accuracy} for r in rows]))
    else:
        print(format_accuracy(rows, args.method))
    skipped = len(lines) - rows[-1].questions
    if skipped:
        print(f"{skipped} lines without a category or a correctness were skipped", file=sys.stderr)
    return 0


def _read_jsonl(path: Path) -> list[dict]:
    with path.open(encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def _as_json(results: Sequence[PassAtK]) -> list[dict]:
    return [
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


def _independent(path: Path, args: argparse.Namespace, ks: Sequence[int]) -> list[PassAtK] | None:
    """Pass@k of independent attempts (one line each); None when some need --url to be scored."""
    records = _read_jsonl(path)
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
            return None
        with Client(url_from_env(args.url)) as client:
            results = client.reward_batch(
                [item_from_record(records[i], args.expert, args.reward) for i in unscored]
            )
        for i, result in zip(unscored, results, strict=True):
            if isinstance(result, ItemError):
                records[i]["error"] = result.to_dict()  # a failed attempt, reported in `errors`
            else:
                records[i]["success"] = result.success
    return pass_at_k(records, ks)


def _passk(args: argparse.Namespace) -> int:
    ks = tuple(int(k) for k in args.k.split(","))
    if args.turns is None:
        if args.independent is not None:
            print("--independent goes with --turns (the episodes file is --input)", file=sys.stderr)
            return 2
        results = _independent(args.input, args, ks)
        if results is None:
            return 2
        print(json.dumps(_as_json(results)) if args.json else table(results))
        return 0
    return _passk_turns(args, ks)


def _passk_turns(args: argparse.Namespace, ks: tuple[int, ...]) -> int:
    """Pass@k with feedback of an episodes file, next to Pass@k of independent attempts when given."""
    if not 1 <= args.turns <= MAX_ATTEMPTS:
        print(f"--turns must be 1..{MAX_ATTEMPTS} (the attempts /feedback takes)", file=sys.stderr)
        return 2
    if args.k == DEFAULT_K_ARG:  # the paper's k up to K, and K itself
        ks = tuple(sorted({k for k in ks if k <= args.turns} | {args.turns}))
    elif max(ks) > args.turns:
        print(f"--k {args.k}: k cannot exceed --turns {args.turns}", file=sys.stderr)
        return 2
    episodes = episodes_of(_read_jsonl(args.input))
    with Client(url_from_env(args.url)) as client:
        scores = score_episodes(client, episodes, args.turns, expert=args.expert, reward=args.reward)
    feedback = feedback_pass_at_k(scores, ks)
    independent = None if args.independent is None else _independent(args.independent, args, ks)
    if args.independent is not None and independent is None:
        return 2
    if args.json:
        rows = [
            {"env": r.env, "tasks": r.tasks, "episodes": r.episodes, "attempts": r.attempts,
             "shortest": r.shortest, "errors": r.errors, "reward_mean": r.reward_mean,
             "pass_at_percent": {str(k): v for k, v in r.percent().items()}}
            for r in feedback
        ]
        print(json.dumps({"turns": args.turns, "with_feedback": rows,
                          "independent": None if independent is None else _as_json(independent)}))
        return 0
    print(f"Pass@k with feedback (first {args.turns} attempts of each episode, through /feedback):")
    print(feedback_table(feedback))
    if independent is not None:
        print(f"Pass@k of independent attempts ({args.independent}):")
        print(table(independent))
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
        if args.command == "accuracy":
            return _accuracy(args)
        return _passk(args)
    except (VaoraError, ValueError, OSError) as exc:
        print(f"vaora-client {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
