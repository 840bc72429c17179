"""The `vaora` command: one subcommand per module, each registering its own parser."""

from __future__ import annotations

import argparse
import importlib
import sys

# Each module has `register(subparsers)`, which adds its parser and sets `func(args) -> int`.
COMMAND_MODULES = (
    "service.commands.simulate",
    "service.commands.serve",
    "service.commands.reward",
    "service.commands.expert",
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser."""
    parser = argparse.ArgumentParser(prog="vaora", description="VAORA reward service and tools")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `vaora` console script."""
    from service.pool.ray_cluster import RayUnavailableError  # imports no ray

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RayUnavailableError as exc:  # --ray without the extra, or no cluster there
        print(f"vaora: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line, not a traceback; a batch's complete lines are kept
        resumable = args.command in ("reward", "simulate")
        kept = " (the complete lines written so far are kept: rerun with --resume to continue)" if resumable else ""
        print(f"\nvaora {args.command}: interrupted{kept}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
