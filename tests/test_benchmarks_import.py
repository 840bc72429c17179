"""Every benchmark script imports against the current code: a moved or renamed module breaks this test,
not a user's benchmark run weeks later. (Running them is `benchmarks/`' business: minutes each.)"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
SCRIPTS = sorted(BENCHMARKS.glob("*.py"))


def test_the_benchmarks_folder_is_found() -> None:
    assert len(SCRIPTS) >= 10 and (BENCHMARKS / "load.py") in SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_benchmark_script_imports(script: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # as when run as a script: its folder is on sys.path
    spec = importlib.util.spec_from_file_location(f"benchmark_{script.stem}", script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # top-level imports only; `main()` runs under `__main__`
    if not callable(getattr(module, "main", None)):  # a helper module: another benchmark must use it
        uses = re.compile(rf"^\s*(from {script.stem} import|import {script.stem}\b)", re.M)
        users = [p.name for p in SCRIPTS if p != script and uses.search(p.read_text())]
        assert users, f"{script.name} has no main() and no benchmark imports it"
