"""Every benchmark script imports against the current code: a moved or renamed module breaks this test,
not a user's benchmark run weeks later. (Running them is `benchmarks/`' business: minutes each.)"""

from __future__ import annotations

import importlib.util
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
    assert callable(getattr(module, "main", None)) or script.name == "phyre_official.py", script.name
