"""`vaora-client`: score, dataset and passk from the command line."""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ._config import API_KEY_ENV_VAR, RETRY_TOTAL_ENV_VAR, URL_ENV_VAR, RetryPolicy, url_from_env
from ._episode import MAX_ATTEMPTS
from .client import AsyncClient, Client
from .datasets import FORMATS, build_dataset
from .errors import ConnectError, HTTPStatusError, ItemError, TimeoutError, VaoraError
from .models import REWARD_PRESETS
from .passk import DEFAULT_KS, PassAtK, failed_of, pass_at_k, readable_records, success_of, table
from .passk_feedback import episodes_of, feedback_pass_at_k, feedback_table, score_episodes
from .resume import ResumeError
from .score import BadLine, ScoreJob, item_from_record, score_file

EXIT_ERROR = 1  # the service refused, or an input could not be read
EXIT_USAGE = 2  # a wrong flag, or an output that would be mixed or lost (--resume / --overwrite)
EXIT_STOPPED = 3  # score stopped early on a failing service; rerun with --resume
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)
DEFAULT_K_ARG = ",".join(map(str, DEFAULT_KS))
EXPERTS = ("dqn", "mc", "hybrid", "sim", "none")
EXPERT_SPLITS = ("full", "cross1", "cross2", "cross3")


def _add_scoring_flags(parser: argparse.ArgumentParser, url_help: str, when: str) -> None:
    """--url, --expert, --expert-split, --reward: the same words on every command that scores."""
    parser.add_argument("--url", help=url_help)
    parser.add_argument("--expert", choices=EXPERTS, help=f"expert {when} (default: the server's)")
    parser.add_argument(
        "--expert-split", choices=EXPERT_SPLITS,
        help=f"shipped learned expert {when}: the split you train on (default: the server's, full); "
        "docs/api.md 'Choosing an expert'",
    )
    parser.add_argument("--reward", choices=REWARD_PRESETS, help=f"reward preset {when} (default: the server's)")


def _add_output_flags(parser: argparse.ArgumentParser, what: str) -> None:
    """--resume, --overwrite, --quiet: the same words on every command that writes a JSONL output."""
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--resume", action="store_true",
        help=f"keep the lines already in {what} and do the rest; refused unless it was made from the same "
        "input bytes and settings (recorded beside it in OUTPUT.run.json)",
    )
    mode.add_argument("--overwrite", action="store_true", help=f"start {what} again")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--no-progress", dest="quiet", action="store_true", help=argparse.SUPPRESS)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vaora-client", description=__doc__,
        epilog=f"The service is --url, else ${URL_ENV_VAR}, else http://127.0.0.1:8000; a server started with "
        f"VAORA_API_KEY needs the same key in ${API_KEY_ENV_VAR} here. An existing output is never mixed: "
        "--resume continues it (same input and settings only), --overwrite starts it again.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    url_help = f"service URL (default ${URL_ENV_VAR} or http://127.0.0.1:8000)"

    score = sub.add_parser(
        "score", help="score completions.jsonl into scored.jsonl (--resume to continue one)",
        description="Each output line is its input line plus `reward` (the breakdown) or `error` (the "
        "service's code and message, the input line number). Exit 0 done, 1 refused, 2 usage or an output "
        "that would be mixed, 3 stopped by an outage (rerun with --resume), 130 Ctrl-C.",
    )
    score.add_argument("--input", required=True, type=Path)
    score.add_argument("--output", required=True, type=Path)
    _add_scoring_flags(score, url_help, "for lines that name none")
    score.add_argument("--concurrency", type=int, default=8, help="batch requests in flight (default 8)")
    score.add_argument("--batch-size", type=int, default=64, help="lines per request (default 64)")
    score.add_argument(
        "--max-attempts",
        type=int,
        help=f"attempts per request before stopping (default: no cap; ${RETRY_TOTAL_ENV_VAR} "
        "seconds, 600 when unset, bound every request once the service has answered)",
    )
    _add_output_flags(score, "--output")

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
    data.add_argument(
        "--tool", help="Virtual Tools: one tool per row (obj1, obj2 or obj3; 'all': a row per tool); "
        "default: every tool of the task, one row each"
    )
    data.add_argument(
        "--overwrite", action="store_true",
        help="replace files already in --out (refused otherwise; a dataset is written whole, so there is "
        "nothing to --resume)",
    )

    passk = sub.add_parser("passk", help="Pass@k of sampled attempts per task")
    passk.add_argument(
        "--input", required=True, type=Path, help="JSONL: task_id, env?, tool?, attempt?, success"
    )
    passk.add_argument("--k", default=DEFAULT_K_ARG, help="comma list (default 1,3,5)")
    _add_scoring_flags(
        passk, "score lines that carry a completion but no success through this service", "when scoring lines"
    )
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
    return parser


def _read_jsonl(path: Path) -> list[dict]:
    """The records of a JSONL file; a line that is not a JSON object is reported with its number, skipped."""
    records, bad = readable_records(path.read_text(encoding="utf-8").splitlines())
    _report_bad(path, bad)
    return records


def _report_bad(path: Path, bad: Sequence[tuple[int, str]]) -> None:
    for number, why in bad[:10]:
        print(f"{path}: line {number}: {why}; not counted", file=sys.stderr)
    if len(bad) > 10:
        print(f"{path}: ... and {len(bad) - 10} more such lines", file=sys.stderr)
    if bad:
        print(f"{path}: {len(bad)} bad lines not counted", file=sys.stderr)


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
    """Pass@k of independent attempts (one line each); None when some need --url to be scored.

    Lines without a task id, or without a success, an error or a completion, are reported and not counted.
    """
    records = _read_jsonl(path)
    unscored = [
        i for i, r in enumerate(records) if success_of(r) is None and not failed_of(r) and "completion" in r
    ]
    url = args.url or os.environ.get(URL_ENV_VAR)
    if unscored:
        if not url:
            print(
                f"{len(unscored)} lines have a completion but no success: pass --url (or set ${URL_ENV_VAR}) "
                "to score them",
                file=sys.stderr,
            )
            return None
        items, sent = [], []
        for i in unscored:
            try:
                items.append(item_from_record(records[i], args.expert, args.reward, args.expert_split))
                sent.append(i)
            except BadLine as exc:  # a failed attempt of its task, counted under `errors`
                records[i]["error"] = {"code": "bad_input", "message": str(exc), "field": exc.field}
        with Client(url) as client:
            results = client.reward_batch(items) if items else []
        for i, result in zip(sent, results, strict=True):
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
            return EXIT_USAGE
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
        scores = score_episodes(
            client, episodes, args.turns, expert=args.expert, reward=args.reward, expert_split=args.expert_split
        )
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
        summary = await build_dataset(
            client, args.env, args.split, args.out, formats, args.limit, tool=args.tool, overwrite=args.overwrite
        )
    print(f"{summary.rows} prompts written: " + ", ".join(summary.paths))
    return 0


def _score(args: argparse.Namespace) -> int:
    job = ScoreJob(
        input=args.input,
        output=args.output,
        url=url_from_env(args.url),
        concurrency=args.concurrency,
        batch_size=args.batch_size,
        expert=args.expert,
        expert_split=args.expert_split,
        reward=args.reward,
        progress=not args.quiet,
        retry=RetryPolicy(max_attempts=args.max_attempts),
        resume=args.resume,
        overwrite=args.overwrite,
    )
    summary = asyncio.run(score_file(job))
    print(summary.table())
    return EXIT_STOPPED if summary.stopped else 0


def _refusal(exc: HTTPStatusError) -> str:
    """A 401/403 in words: what the server said (key missing, key wrong) and what to set."""
    return (
        f"the service refused the request ({exc.status_code} {exc.code or ''}): {exc.message}. Set "
        f"${API_KEY_ENV_VAR} to one of the server's keys; running again as is cannot help"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 error, 2 usage, 3 score stopped early, 130 Ctrl-C)."""
    args = _parser().parse_args(argv)
    name = f"vaora-client {args.command}"
    logging.basicConfig(level=logging.WARNING, format=f"{name}: %(message)s", stream=sys.stderr)
    try:
        if args.command == "score":
            return _score(args)
        if args.command == "dataset":
            return asyncio.run(_dataset(args))
        return _passk(args)
    except KeyboardInterrupt:
        kept = " (the complete lines written so far are kept: rerun with --resume to continue)"
        print(f"\n{name}: interrupted{kept if args.command == 'score' else ''}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ResumeError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except HTTPStatusError as exc:
        print(f"{name}: {_refusal(exc) if exc.status_code in (401, 403) else exc}", file=sys.stderr)
        return EXIT_ERROR
    except (ConnectError, TimeoutError) as exc:
        print(f"{name}: {exc.message}", file=sys.stderr)  # one line: "cannot reach URL: ..."
        return EXIT_ERROR
    except (VaoraError, ValueError, OSError) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
