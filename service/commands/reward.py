"""`vaora reward`: score a JSONL file of completions without a server (`/reward` items, same pool)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from service.commands.jsonl import add_batch_flags, echo, line_job, prepare_output, run_lines, summary
from service.commands.resume import ResumeError

# Defaults a line that names none is scored with, and the experts' knobs: what makes a score.
RESULT_SETTINGS = ("expert", "expert_split", "reward", "mc_k", "mc_sigma", "hybrid_k", "hybrid_prior")


def run(args: argparse.Namespace) -> int:
    """Score every line of --input into --output, in input order, on a worker pool."""
    if args.ray is not None and args.workers:
        print("--workers sizes the local pool; with --ray every CPU of the cluster works", file=sys.stderr)
        return 2
    from service.http.edge.reward import reward_job
    from service.http.limits import Limits
    from service.http.schemas import RewardItemIn
    from service.registry import experts
    from service.settings import Settings

    overrides: dict[str, Any] = {
        name: getattr(args, name) for name in ("expert", "expert_split", "reward", "workers")
        if getattr(args, name)
    }
    settings = Settings(**overrides)
    limits = Limits.of(settings)
    try:
        skip = prepare_output(args, "vaora reward", result_settings(settings))
    except ResumeError as exc:
        print(f"vaora reward: {exc}", file=sys.stderr)
        return 2
    done, errors, kept = run_lines(
        args,
        settings,
        lambda line: line_job(line, RewardItemIn, lambda item: reward_job(item, limits)),
        lambda line, result: {**echo(line), "reward": result.value},
        "completion",
        expert=experts.get(settings.expert).learned,  # lines naming a learned expert load it on first use
        skip=skip,
    )
    print(summary("scored", done, errors, kept), file=sys.stderr)
    return 0


def result_settings(settings: Any) -> dict[str, Any]:
    """The settings that change a line's score when it names none (recorded beside the output)."""
    from service.vaora import REWARD_VERSION

    return {
        **{name: getattr(settings, name) for name in RESULT_SETTINGS},
        "reward_version": REWARD_VERSION,
    }


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `vaora reward`."""
    from service.registry import experts
    from service.registry.splits import EXPERT_SPLITS
    from service.vaora.presets import REWARD_PRESETS

    names = "|".join(f'"{name}"' for name in experts.names())
    parser = subparsers.add_parser(
        "reward",
        help="score a JSONL file of completions (no server)",
        description='Input lines: /reward items, {"env": "phyre", "task_id": "00000:000", "completion": '
        f'"...", "expert"?: {names}, "expert_split"?, "reward"?: preset, '
        '"config"?: {...}} or {"outcome": {...}, "completion": "..."}, plus an optional "id" echoed back. Output lines: '
        'the input without the completion, plus "reward" (the /reward breakdown) or "error". '
        "A bad line gets an error; the run goes on.",
    )
    parser.add_argument("--input", required=True, help="JSONL file of completions ('-' for stdin)")
    parser.add_argument("--output", required=True, help="JSONL file of breakdowns ('-' for stdout)")
    parser.add_argument("--workers", type=int, default=0, help="worker processes (default: one per core)")
    parser.add_argument(
        "--expert",
        choices=experts.names(),
        default=None,
        help="expert for lines that name none (default VAORA_EXPERT, dqn)",
    )
    parser.add_argument(
        "--expert-split", choices=EXPERT_SPLITS, default=None,
        help="learned expert for lines that name none (default VAORA_EXPERT_SPLIT, full)",
    )
    parser.add_argument(
        "--reward", choices=REWARD_PRESETS, default=None,
        help="reward preset for lines that name none (default VAORA_REWARD, vaora)",
    )
    add_batch_flags(parser)
    parser.set_defaults(func=run)
