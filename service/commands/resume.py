"""Resuming a batch command: keep the complete lines of a half-written output, skip their inputs."""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path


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
