"""`vaora reward` (batch scoring without a server) and `vaora serve`'s settings, run as real commands."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from service.settings import Settings
from service.vaora import score
from sim import get

ROOT = Path(__file__).resolve().parents[1]
COMPLETION = "<action>[80, 120, 12]</action>"


def test_reward_command_scores_in_order_and_reports_bad_lines(tmp_path: Path) -> None:
    lines = [
        json.dumps({"task_id": "00000:000", "completion": COMPLETION, "expert": "sim", "id": 1}),
        "not json",
        json.dumps({"task_id": "99999:999", "completion": COMPLETION, "expert": "sim", "id": 3}),
        json.dumps({"task_id": "00000:000", "completion": 5, "id": 4}),
        json.dumps({"task_id": "00000:000", "completion": COMPLETION, "expert": "none", "id": 5}),
        json.dumps({"task_id": "00000:000", "completion": COMPLETION, "expert": "none", "reward": "binary",
                    "id": 6}),
        json.dumps({"task_id": "00000:000", "completion": COMPLETION, "expert_splt": "full", "id": 7}),
    ]
    source = tmp_path / "in.jsonl"
    source.write_text("\n".join(lines) + "\n")
    target = tmp_path / "out.jsonl"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "service",
            "reward",
            "--input",
            str(source),
            "--output",
            str(target),
            "--workers",
            "1",
            "--quiet",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    out = [json.loads(line) for line in target.read_text().splitlines()]
    assert [o.get("id") for o in out] == [1, None, 3, 4, 5, 6, 7]
    assert [o.get("error", {}).get("field") for o in out] == [
        None, "line", "task_id", "completion", None, None, "expert_splt"]
    assert out[5]["reward"]["reward"] == "binary" and out[4]["reward"]["reward"] == "vaora"
    outcome = get("phyre").simulate("00000:000", [80, 120, 12], "pixel")
    want = score(COMPLETION, outcome, 1.0).to_dict()
    assert {k: out[4]["reward"][k] for k in want} == want
    assert "scored 7 lines, 4 with errors" in run.stderr


def test_serve_help_lists_every_setting_with_its_default_and_help() -> None:
    run = subprocess.run([sys.executable, "-m", "service", "serve", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    text = "".join(run.stdout.split())  # argparse wraps lines (at spaces and hyphens): compare without spaces
    for name, field in Settings.model_fields.items():
        variable = f"VAORA_{name.upper()}"
        assert variable in text, name
        if name == "api_key":  # a secret: the environment only, never a flag (it would show in `ps`)
            assert "--api-key" not in text
            continue
        assert f"--{name.replace('_', '-')}" in text, name
        assert "".join(field.description.split()).rstrip(".") in text, name
        if field.default_factory is None:
            assert "".join(f"default {field.default!r}; {variable}".split()) in text, name


def test_a_flag_overrides_its_variable(monkeypatch) -> None:
    from service.commands.main import build_parser
    from service.commands.serve import settings_from

    monkeypatch.setenv("VAORA_MC_K", "5")
    monkeypatch.setenv("VAORA_EXPERT", "none")
    settings = settings_from(build_parser().parse_args(["serve", "--mc-k", "7", "--no-log-json"]))
    assert (settings.mc_k, settings.expert, settings.log_json) == (7, "none", False)


def test_env_vars_are_read(monkeypatch) -> None:
    monkeypatch.setenv("VAORA_WORKERS", "3")
    monkeypatch.setenv("VAORA_EXPERT", "none")
    settings = Settings()
    assert settings.workers == 3 and settings.expert == "none"
    assert "workers = 3" in settings.describe()


def test_serve_refuses_a_bad_setting() -> None:
    run = subprocess.run(
        [sys.executable, "-m", "service", "serve", "--workers", "0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2 and "workers" in run.stderr
