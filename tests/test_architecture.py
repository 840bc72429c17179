"""The import graph: the layer contracts of pyproject.toml's [tool.importlinter] hold (no loop, nothing upward)."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parent.parent


def test_the_import_contracts_hold(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    # import-linter configures logging with disable_existing_loggers: every logger made before it would
    # stay silent for the rest of the session (the adapters' warnings, the client's retry log).
    made = logging.root.manager.loggerDict.values()
    loggers = [logging.getLogger(), *(logger for logger in made if isinstance(logger, logging.Logger))]
    before = [(logger, logger.disabled, logger.level, list(logger.handlers), logger.propagate) for logger in loggers]
    try:
        code = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True)
    finally:
        for logger, disabled, level, handlers, propagate in before:
            logger.disabled, logger.propagate = disabled, propagate
            logger.setLevel(level)
            logger.handlers[:] = handlers
    report = capsys.readouterr().out
    assert code == 0, report
    assert "0 broken" in report
