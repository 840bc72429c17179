"""Reference data the tests read from outside the repository, where its setting names it.

The development sets are research data, not part of the repository: the PHYRE one (actions the real
PHYRE simulated, docs/phyre.md "The development set and the test fixture") where `VAORA_PHYRE_DEV`
names it, the Virtual Tools one (human placements replayed by the original engine, docs/vtools.md)
where `VAORA_VTOOLS_DEV` does; by default both are in shared/reference/ in the folder beside the
checkout. The tests keep only line numbers into them (tests/data/*_lines.json).
"""

from __future__ import annotations

import json
import os
from functools import cache
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared" / "reference"
DATA = Path(__file__).parent / "data"


@cache
def _rows(setting: str, name: str) -> tuple[dict, ...]:
    path = Path(os.environ.get(setting) or SHARED / name)
    if not path.is_file():
        pytest.fail(f"the development set is not at {path}: set {setting} to {name}", pytrace=False)
    return tuple(json.loads(line) for line in path.read_text().splitlines() if line.strip())


def phyre_dev_rows() -> tuple[dict, ...]:
    """Every row of the PHYRE development set, in file order."""
    return _rows("VAORA_PHYRE_DEV", "phyre_dev.jsonl")


def phyre_reference() -> dict[str, list[dict]]:
    """{"solutions": one known solution per template, "sample": INVALID and valid actions}: dev rows."""
    rows = phyre_dev_rows()
    lines = json.loads((DATA / "phyre_reference_lines.json").read_text())
    return {key: [rows[i] for i in lines[key]] for key in ("solutions", "sample")}


def vtools_placements() -> list[dict]:
    """A sample of the Virtual Tools dev set's placements (level, tool, pos, illegal, success)."""
    rows = _rows("VAORA_VTOOLS_DEV", "vtools_dev.jsonl")
    return [rows[i] for i in json.loads((DATA / "vtools_placement_lines.json").read_text())["lines"]]
