"""Safe resume of `vaora reward|simulate`: a sidecar records what made an output; a mismatch is refused.

`OUTPUT.run.json` beside the output holds the command, the input file's size and SHA-256 and every
setting that changes a result. With lines already in the output a run must say `--resume` (checked
against that record: same input bytes, same settings, else refused naming each difference; the torn
last line is cut) or `--overwrite` (start again). The client's `vaora-client score` writes the same
sidecar with the same words (`clients/vaora_client/resume.py`; the client installs without this package).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

SIDECAR_SUFFIX = ".run.json"
FORMAT = 1  # of the sidecar
HASH_CHUNK = 1 << 20


class ResumeError(ValueError):
    """The output cannot be continued or replaced as asked; the message says why and what to pass."""


def run_record(command: str, source: Path, settings: Mapping[str, Any]) -> dict[str, Any]:
    """The sidecar's content: the command, the input (path, bytes, SHA-256), the settings."""
    digest, size = hashlib.sha256(), 0
    with source.open("rb") as f:
        while block := f.read(HASH_CHUNK):
            digest.update(block)
            size += len(block)
    return {
        "format": FORMAT,
        "command": command,
        "input": {"path": str(source), "bytes": size, "sha256": digest.hexdigest()},
        "settings": dict(settings),
    }


def sidecar_path(output: Path) -> Path:
    """`OUTPUT.run.json`."""
    return output.with_name(output.name + SIDECAR_SUFFIX)


def differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """What differs between the run that made an output and this one, in words."""
    if old.get("format") != FORMAT:
        return [f"its record is of another format ({old.get('format')!r}, this run writes {FORMAT})"]
    out = []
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


def check_flags(output: Path, *, resume: bool, overwrite: bool) -> None:
    """Refuse, before any work, an output with lines when neither flag says what to do with it."""
    if resume and overwrite:
        raise ResumeError("--resume and --overwrite exclude each other: pick one")
    if output.exists() and output.stat().st_size > 0 and not (resume or overwrite):
        lines = output.read_bytes().count(b"\n")
        raise ResumeError(
            f"{output} already exists ({lines} complete lines): pass --resume to continue it "
            "(checked against the input and settings that made it) or --overwrite to start again"
        )


def open_output(output: Path, record: Mapping[str, Any], *, resume: bool, overwrite: bool) -> int:
    """Make `output` ready for this run; the number of its lines kept (the input lines to skip).

    Raises:
        ResumeError: as `check_flags`; or `resume` and the output has no record or another run's.
    """
    check_flags(output, resume=resume, overwrite=overwrite)
    side = sidecar_path(output)
    if resume and output.exists() and output.stat().st_size > 0:
        try:
            old = json.loads(side.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ResumeError(
                f"cannot resume {output}: there is no {side.name} saying which input and settings made it; "
                "pass --overwrite to start again"
            ) from None
        except ValueError as exc:
            raise ResumeError(f"cannot resume {output}: {side.name} is not JSON ({exc}); pass --overwrite") from None
        diffs = differences(old if isinstance(old, dict) else {}, record)
        if diffs:
            raise ResumeError(
                f"cannot resume {output}: it was made by another run. " + "; ".join(diffs)
                + ". Rerun with the same input and settings, or pass --overwrite to start again"
            )
        return resume_point(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_bytes(b"")
    side.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    return 0


def resume_point(output: str | Path) -> int:
    """Complete lines already in `output` (a torn last line is cut off); 0 when there is none."""
    path = Path(output)
    if str(output) == "-" or not path.exists():
        return 0
    data = path.read_bytes()
    keep = data.rfind(b"\n") + 1
    if keep < len(data):
        with path.open("r+b") as handle:
            handle.truncate(keep)
            handle.flush()
            os.fsync(handle.fileno())
    return data.count(b"\n", 0, keep)


def skip_answered(lines: Iterable[str], answered: int) -> Iterator[str]:
    """The non-blank lines after the first `answered` (each non-blank input line has one output line)."""
    seen = 0
    for line in lines:
        if not line.strip():
            continue
        if seen < answered:
            seen += 1
            continue
        yield line
