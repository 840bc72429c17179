"""Safe resume of a JSONL batch job: a sidecar records what made an output, a mismatch is refused.

`OUTPUT.run.json` sits beside the output: the command, the input file's size and SHA-256, and every
setting that changes a result. A later run on the same output must say what it wants:

- neither `--resume` nor `--overwrite`: refused while the output has lines (with the two flags as the hint);
- `--overwrite`: the output is emptied and the sidecar rewritten;
- `--resume`: the sidecar must match this run (same input bytes, same settings), else refused with the
  differences named; the complete lines stay, a torn last line is cut, the rest of the input runs.

`vaora reward` and `vaora simulate` (`service/resume.py`) write the same sidecar with the same words.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["ResumeError", "RunRecord", "check_flags", "open_output", "sidecar_path"]

SIDECAR_SUFFIX = ".run.json"
FORMAT = 1  # of the sidecar; a sidecar of another format is not resumed
HASH_CHUNK = 1 << 20


class ResumeError(ValueError):
    """The output cannot be continued or replaced as asked; the message says why and what to pass."""


@dataclass(frozen=True, slots=True)
class RunRecord:
    """What made an output: the command, its input file and the settings that change a result."""

    command: str
    input: Path
    settings: Mapping[str, Any]

    def to_json(self) -> dict[str, Any]:
        """The sidecar's content (the input as its path, byte count and SHA-256)."""
        return {
            "format": FORMAT,
            "command": self.command,
            "input": {"path": str(self.input), **file_fingerprint(self.input)},
            "settings": dict(self.settings),
        }


def file_fingerprint(path: Path) -> dict[str, Any]:
    """`{"bytes", "sha256"}` of a file."""
    digest = hashlib.sha256()
    size = 0
    with path.open("rb") as f:
        while block := f.read(HASH_CHUNK):
            digest.update(block)
            size += len(block)
    return {"bytes": size, "sha256": digest.hexdigest()}


def sidecar_path(output: Path) -> Path:
    """Where the record of `output` lives: `OUTPUT.run.json`."""
    return output.with_name(output.name + SIDECAR_SUFFIX)


def _complete_lines(output: Path) -> tuple[int, int]:
    """(complete lines, their bytes) of `output`: a torn last line, or one that is not JSON, is not counted."""
    lines = keep = 0
    with output.open("rb") as f:
        for raw in f:
            if not raw.endswith(b"\n"):
                break
            try:
                json.loads(raw)
            except ValueError:
                break
            lines, keep = lines + 1, keep + len(raw)
    return lines, keep


def differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """What differs between a recorded run and this one, in words (empty: the same run)."""
    out = []
    if old.get("format") != FORMAT:
        return [f"its record is of another format ({old.get('format')!r}, this run writes {FORMAT})"]
    if old.get("command") != new["command"]:
        out.append(f"command: it was made by {old.get('command')!r}, this is {new['command']!r}")
    was, now = old.get("input") or {}, new["input"]
    if (was.get("sha256"), was.get("bytes")) != (now["sha256"], now["bytes"]):
        out.append(
            f"input: it was made from {was.get('path')!r} ({was.get('bytes')} bytes, sha256 "
            f"{str(was.get('sha256'))[:12]}...), this input is {now['path']!r} ({now['bytes']} bytes, "
            f"sha256 {now['sha256'][:12]}...)"
        )
    settings_was, settings_now = old.get("settings") or {}, new["settings"]
    for name in sorted(set(settings_was) | set(settings_now)):
        if settings_was.get(name) != settings_now.get(name):
            before, after = settings_was.get(name), settings_now.get(name)
            out.append(f"{name}: it was made with {before!r}, this run has {after!r}")
    return out


def _has_lines(output: Path) -> bool:
    return output.exists() and output.stat().st_size > 0


def check_flags(output: Path, *, resume: bool, overwrite: bool) -> None:
    """Refuse, before any work, an output that has lines when neither flag says what to do with it.

    Raises:
        ResumeError: Both flags, or an output with lines and neither flag.
    """
    if resume and overwrite:
        raise ResumeError("--resume and --overwrite exclude each other: pick one")
    if _has_lines(output) and not (resume or overwrite):
        lines, _ = _complete_lines(output)
        raise ResumeError(
            f"{output} already exists ({lines} complete lines): pass --resume to continue it "
            "(checked against the input and settings that made it) or --overwrite to start again"
        )


def open_output(output: Path, record: RunRecord, *, resume: bool, overwrite: bool) -> int:
    """Make `output` ready for this run; returns how many of its lines are kept (the input lines to skip).

    Raises:
        ResumeError: The output has lines and neither flag was given; or `resume` and the output was made
            by another input or other settings (each difference named); or `resume` with no record.
    """
    check_flags(output, resume=resume, overwrite=overwrite)
    side = sidecar_path(output)
    fresh = record.to_json()
    if _has_lines(output) and resume:
        try:
            old = json.loads(side.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ResumeError(
                f"cannot resume {output}: there is no {side.name} saying which input and settings made it; "
                "pass --overwrite to start again"
            ) from None
        except ValueError as exc:
            raise ResumeError(f"cannot resume {output}: {side.name} is not JSON ({exc}); pass --overwrite") from None
        diffs = differences(old if isinstance(old, dict) else {}, fresh)
        if diffs:
            raise ResumeError(
                f"cannot resume {output}: it was made by another run. "
                + "; ".join(diffs)
                + ". Rerun with the same input and settings, or pass --overwrite to start again"
            )
        lines, keep = _complete_lines(output)
        if keep < output.stat().st_size:
            with output.open("r+b") as f:
                f.truncate(keep)
                f.flush()
                os.fsync(f.fileno())
        return lines
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_bytes(b"")
    side.write_text(json.dumps(fresh, indent=1) + "\n", encoding="utf-8")
    return 0
