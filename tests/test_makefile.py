"""`make test` prints the seed of its random order, and that is the seed the run uses: the printed
`make test SEED=N` must rerun a failure in the same order."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make (the README's commands use it)")
def test_the_printed_seed_is_the_seed_the_run_uses() -> None:
    dry = subprocess.run(["make", "-n", "test"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    printed = re.findall(r"make test SEED=(\d+)", dry)
    used = re.findall(r"pytest .*--randomly-seed=(\d+)", dry)
    assert len(printed) == 1 and printed == used, dry[-2000:]
