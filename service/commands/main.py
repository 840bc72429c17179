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
    "service.commands.craft",
)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser: every subcommand, or only `command`'s when it names one.

    A batch run pays for the imports of its own subcommand only (`vaora expert`'s pull in torch, a
    couple of CPU-seconds); `vaora --help` or an unknown name still gets every subcommand.
    """
    parser = argparse.ArgumentParser(prog="vaora", description="VAORA reward service and tools")
    subparsers = parser.add_subparsers(dest="command", required=True)
    names = [name for name in COMMAND_MODULES if name.rsplit(".", 1)[1] == command] or COMMAND_MODULES
    for name in names:
        importlib.import_module(name).register(subparsers)
    return parser


def _command(argv: list[str]) -> str | None:
    """The subcommand `argv` names (its first word), or None."""
    return argv[0] if argv and not argv[0].startswith("-") else None


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `vaora` console script."""
    from service.pool.ray_cluster import RayUnavailableError  # imports no ray

    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(_command(argv)).parse_args(argv)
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
