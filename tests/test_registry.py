"""One registry per choice: an expert or an environment added in its own module plus one registry line
reaches the settings, the request schemas, the edge, the worker, /limits and `vaora serve --help`.

The registrations run in a fresh interpreter before anything reads the registries (as a line in
`service.registry.experts.EXPERTS` or `sim.registry.ENVIRONMENTS` would), so this suite's own process
keeps the shipped registries.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHECK = r'''
import json
from service.registry import experts
experts.register(experts.ExpertKind("toy", "a constant p", model="toy_registrations:build", envs=("phyre",)))
import sim
sim.register("toyenv", "toy_registrations:ToyEnvironment")

from service.commands.main import build_parser
from service.http.edge import decode
from service.http.limits import Limits
from service.http.schemas import LimitsOut
from service.registry import catalog
from service.settings import Settings
from service.work import run_job

settings = Settings(expert="toy", envs="phyre,toyenv", workers=1)
limits = Limits.of(settings)
out = {}
dqn = decode("dqn", json.dumps({"task_id": "00000:000", "actions": [[0.5, 0.5, 0.5]] * 3,
                                 "expert": "toy"}).encode(), limits)
out["dqn"] = run_job(dqn.entries[0]).data["p_success"]
item = {"task_id": "00000:000", "completion": "<action>[128, 40, 10]</action>"}  # no expert: the default
reward = run_job(decode("reward", json.dumps(item).encode(), limits).entries[0]).data
out["reward"] = [reward["expert"], reward["p_success"], reward["status"]]
toy_env = {"env": "toyenv", "task_id": sim.get("toyenv").task_ids()[0], "completion": item["completion"]}
other = run_job(decode("reward", json.dumps(toy_env).encode(), limits).entries[0]).data
out["toyenv"] = [other["expert"], other["status"] is not None, sim.get("toyenv").task_ids()]
toy_item = {"env": "toyenv", "task_id": "00000:000", "action": [0.5, 0.5, 0.5]}
simulated = decode("simulate", json.dumps(toy_item).encode(), limits)
out["simulate"] = run_job(simulated.entries[0]).data["status"]
published = LimitsOut.model_validate({**limits.to_dict(), **catalog()})
out["limits"] = [published.experts["toy"].help, published.envs]
parser = build_parser()
out["help"] = parser._subparsers._group_actions[0].choices["serve"].format_help()
print(json.dumps(out))
'''


def test_a_toy_expert_and_env_added_by_one_line_each_reach_every_reader() -> None:
    run = subprocess.run([sys.executable, "-c", CHECK], cwd=ROOT / "tests", capture_output=True, text=True,
                         timeout=240, env={"PYTHONPATH": f"{ROOT}:{ROOT / 'tests'}", "PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.splitlines()[-1])
    assert out["dqn"] == [0.25, 0.25, 0.25]  # /dqn asked the toy's own model
    expert, p, status = out["reward"]
    assert expert == "toy" and p == (0.0 if status == "INVALID" else 0.25)  # the server default is the toy
    # The toy expert covers phyre only: a toyenv item naming no expert is gated by the simulator.
    assert out["toyenv"][0] == "sim" and out["toyenv"][1] and len(out["toyenv"][2]) == 3
    assert out["simulate"] in ("SOLVED", "NOT_SOLVED", "INVALID")
    assert out["limits"] == ["a constant p", ["phyre", "vtools", "craft", "toyenv"]]  # registration order
    assert "{dqn,mc,hybrid,sim,none,toy}" in out["help"]


def test_a_name_is_registered_once() -> None:
    import pytest

    from service.registry import experts

    with pytest.raises(ValueError, match="registered already"):
        experts.register(experts.ExpertKind("dqn", "again", model="x:y"))
    with pytest.raises(ValueError, match="exactly one"):
        experts.register(experts.ExpertKind("both", "neither", model=None))
    assert "both" not in experts.EXPERTS
