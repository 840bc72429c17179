"""Reference data the tests read from outside the repository, where its setting names it.

The PHYRE development set (actions the real PHYRE simulated, docs/phyre.md "The development set and
the test fixture") is research data, not part of the repository: `VAORA_PHYRE_DEV` names the file
(default: shared/reference/phyre_dev.jsonl in the folder beside the checkout). The tests keep only
line numbers into it (tests/data/phyre_reference_lines.json).
"""

from __future__ import annotations

import json
import os
from functools import cache
from pathlib import Path

import pytest

DEV_SETTING = "VAORA_PHYRE_DEV"
DEV_DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "reference" / "phyre_dev.jsonl"
LINES = Path(__file__).parent / "data" / "phyre_reference_lines.json"


@cache
def phyre_dev_rows() -> tuple[dict, ...]:
    """Every row of the PHYRE development set, in file order."""
    path = Path(os.environ.get(DEV_SETTING) or DEV_DEFAULT)
    if not path.is_file():
        pytest.fail(f"the PHYRE dev set is not at {path}: set {DEV_SETTING} to phyre_dev.jsonl", pytrace=False)
    return tuple(json.loads(line) for line in path.read_text().splitlines() if line.strip())


def phyre_reference() -> dict[str, list[dict]]:
    """{"solutions": one known solution per template, "sample": INVALID and valid actions}: dev rows."""
    rows = phyre_dev_rows()
    lines = json.loads(LINES.read_text())
    return {key: [rows[i] for i in lines[key]] for key in ("solutions", "sample")}
