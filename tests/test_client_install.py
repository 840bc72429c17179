"""vaora-client installs alone: a fresh venv with only its declared dependencies, none of the server's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest
from client_fakes import StubService

CLIENTS = Path(__file__).resolve().parents[1] / "clients"
SERVER_PACKAGES = [
    "fastapi",
    "uvicorn",
    "starlette",
    "pydantic",
    "torch",
    "pymunk",
    "Box2D",
    "numpy",
    "PIL",
    "sim",
    "service",
    "expert",
]
PROBE = """
import importlib.util, json, sys
forbidden = {forbidden!r}
found = [name for name in forbidden if importlib.util.find_spec(name) is not None]
import vaora_client, vaora_client.verl, vaora_client.trl, vaora_client.cli, vaora_client.datasets
loaded = sorted({{m.split(".")[0] for m in sys.modules}} & set(forbidden))
with vaora_client.Client({url!r}) as client:
    reward = client.reward("phyre", "00000:001", "SOLVED <action>")
    tasks = client.tasks("phyre")
print(json.dumps({{"found": found, "loaded": loaded, "score": reward.score, "tasks": len(tasks),
                  "file": vaora_client.__file__}}))
"""


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME"}}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def test_fresh_venv_has_no_server_packages_and_client_works(tmp_path: Path) -> None:
    target = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True, system_site_packages=False).create(target)
    python = target / "bin" / "python"
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "-q", str(CLIENTS)],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert install.returncode == 0, install.stderr[-2000:]
    freeze = subprocess.run(
        [str(python), "-m", "pip", "freeze"],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.lower()
    assert "vaora-client" in freeze or "vaora_client" in freeze
    for name in ("fastapi", "torch", "pymunk", "box2d", "uvicorn", "vaora-service"):
        assert f"{name}==" not in freeze, freeze
    with StubService() as server:
        probe = PROBE.format(forbidden=SERVER_PACKAGES, url=server.url)
        run = subprocess.run(
            [str(python), "-c", probe], cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=60
        )
        assert run.returncode == 0, run.stderr[-2000:]
        cli = subprocess.run(
            [str(target / "bin" / "vaora-client"), "--help"],
            cwd=tmp_path,
            env=_env(),
            capture_output=True,
            text=True,
            timeout=60,
        )
        no_extra = subprocess.run(  # `dataset` without the `datasets` extra: the hint names both installs
            [str(target / "bin" / "vaora-client"), "dataset", "--url", server.url, "--env", "phyre",
             "--split", "cross1-test", "--format", "verl", "--limit", "1", "--out", str(tmp_path / "data")],
            cwd=tmp_path,
            env=_env(),
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert no_extra.returncode == 1 and "pip install 'vaora-client[datasets]'" in no_extra.stderr
    assert "pip install './clients[datasets]'" in no_extra.stderr and "Traceback" not in no_extra.stderr
    report = json.loads(run.stdout)
    assert report["found"] == [] and report["loaded"] == []
    assert report["score"] > 0 and report["tasks"] == 5
    assert str(target) in report["file"]  # the installed copy, not the repo's
    assert cli.returncode == 0 and "score" in cli.stdout
    assert sys.prefix != str(target)
