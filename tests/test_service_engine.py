"""The PHYRE engine is never silent: /readyz, /metrics and each outcome name it, and the service
refuses to start on the pybox2d fallback unless told to serve it."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import httpx

from conftest import ROOT, TEST_SETTINGS, free_port
from service.commands.serve import silent_fallback
from service.settings import Settings

# What this installation runs, derived apart from the code under test: is the native core importable?
EXPECTED = "native" if importlib.util.find_spec("phyre_native") is not None else "pybox2d"


def test_readyz_names_each_envs_engine(http: httpx.Client) -> None:
    engines = http.get("/readyz").json()["engines"]
    assert engines["phyre"] == EXPECTED
    assert engines.get("vtools", "chipmunk-js") == "chipmunk-js"  # the default vtools engine


def test_metrics_name_the_engine(http: httpx.Client) -> None:
    text = http.get("/metrics").text
    assert f'vaora_engine_info{{engine="{EXPECTED}",env="phyre"}} 1.0' in text


def test_each_outcome_names_its_engine_and_still_posts_back(http: httpx.Client) -> None:
    outcome = http.post("/simulate", json={"task_id": "00000:000", "action": [0.5, 0.5, 0.5]}).json()
    assert outcome["engine"] == EXPECTED
    answer = http.post("/reward", json={"outcome": outcome, "completion": "<action>[0.5, 0.5, 0.5]</action>"})
    assert answer.status_code == 200, answer.text[:300]


def test_serve_refuses_the_fallback_it_was_not_asked_for(tmp_path: Path) -> None:
    # the native core "not built": a phyre_native that cannot be imported, ahead of the real one
    shadow = tmp_path / "phyre_native"
    shadow.mkdir()
    (shadow / "__init__.py").write_text('raise ImportError("the native core is not built")\n')
    env = {**os.environ, **TEST_SETTINGS, "VAORA_ENVS": "phyre", "VAORA_PORT": str(free_port()),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    env.pop("VAORA_PHYRE_ENGINE", None)
    done = subprocess.run([sys.executable, "-m", "service", "serve"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr[-2000:]
    assert "VAORA_PHYRE_ENGINE=pybox2d" in done.stderr and "refusing to start" in done.stderr


def test_the_fallback_is_served_when_named_or_when_phyre_is_not_served() -> None:
    assert silent_fallback(Settings(phyre_engine="pybox2d")) is None
    assert silent_fallback(Settings(envs="vtools")) is None
    assert silent_fallback(Settings(phyre_engine="native")) is None
