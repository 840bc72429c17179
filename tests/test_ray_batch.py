"""`vaora simulate|reward --ray` and `vaora expert cache --ray` on a real two-node cluster (loopback).

Each output must be byte for byte the local run's, also after a resume and after a worker is killed
mid-batch. Runs where Ray is installed (`make test-integrations`).
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="Ray runs in `make test-integrations` (.venv-integrations)")

from ray_testing import two_node_cluster, worker_processes  # noqa: E402

from expert import cache  # noqa: E402
from sim.phyre.tasks import all_task_ids  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def cluster() -> Iterator[object]:
    with two_node_cluster() as running:
        yield running


def _vaora(*args: str, timeout: float = 400) -> subprocess.CompletedProcess:
    run = subprocess.run(
        [sys.executable, "-m", "service", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run


def _completion(rng: random.Random) -> str:
    x, y, r = rng.randint(5, 250), rng.randint(5, 250), rng.randint(2, 33)
    return (
        "<scene_answer>\n[GREEN BALL] is at [BOTTOM] [90, 196] with size [15].\n</scene_answer>\n"
        f"<action>\n[{x}, {y}, {r}]\n</action>"
    )


def _inputs(folder: Path, n: int, seed: int) -> tuple[Path, Path]:
    """A simulate file and a reward file of `n` lines over many tasks, with bad and blank lines."""
    rng = random.Random(seed)
    tasks = list(all_task_ids()[::61])
    sim_lines, reward_lines = [], []
    for i in range(n):
        task = rng.choice(tasks)
        action = [round(rng.random(), 4) for _ in range(3)]
        sim_lines.append(json.dumps({"env": "phyre", "task_id": task, "action": action, "id": i}))
        expert = ("dqn", "sim", "none", None)[i % 4]
        item = {"task_id": task, "completion": _completion(rng), "id": i}
        reward_lines.append(json.dumps(item if expert is None else {**item, "expert": expert}))
    sim_lines[3] = "not json"
    sim_lines[9] = json.dumps({"env": "phyre", "task_id": "99999:999", "action": [0.5, 0.5, 0.5]})
    reward_lines[4] = "{"
    reward_lines[8] = json.dumps({"task_id": tasks[0], "completion": 5})
    sim_path, reward_path = folder / f"sim-{seed}.jsonl", folder / f"reward-{seed}.jsonl"
    sim_path.write_text("\n".join(sim_lines[:50]) + "\n\n" + "\n".join(sim_lines[50:]) + "\n")
    reward_path.write_text("\n".join(reward_lines) + "\n")
    return sim_path, reward_path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Inputs and their local outputs (the reference bytes)."""
    folder = tmp_path_factory.mktemp("batch")
    sim_in, reward_in = _inputs(folder, 240, seed=1)
    _vaora(
        "simulate",
        "--input",
        str(sim_in),
        "--output",
        str(folder / "sim-local.jsonl"),
        "--workers",
        "1",
        "--quiet",
    )
    _vaora(
        "reward",
        "--input",
        str(reward_in),
        "--output",
        str(folder / "reward-local.jsonl"),
        "--workers",
        "1",
        "--quiet",
    )
    return {"folder": folder, "sim": sim_in, "reward": reward_in}


def test_simulate_on_the_cluster_is_the_local_run(cluster, files: dict[str, Path]) -> None:
    out = files["folder"] / "sim-ray.jsonl"
    run = _vaora("simulate", "--input", str(files["sim"]), "--output", str(out), "--ray", cluster.address)
    assert out.read_bytes() == (files["folder"] / "sim-local.jsonl").read_bytes()
    assert "simulated 240 lines, 2 with errors" in run.stderr
    assert "action/s" in run.stderr  # the progress bar


def test_reward_on_the_cluster_is_the_local_run(cluster, files: dict[str, Path]) -> None:
    out = files["folder"] / "reward-ray.jsonl"
    run = _vaora("reward", "--input", str(files["reward"]), "--output", str(out), "--ray", cluster.address)
    local = (files["folder"] / "reward-local.jsonl").read_bytes()
    assert out.read_bytes() == local
    rows = [json.loads(line) for line in local.splitlines()]
    assert {r["reward"]["expert"] for r in rows if "reward" in r} == {"dqn", "sim", "none"}
    assert "scored 240 lines, 2 with errors" in run.stderr


def test_resume_on_the_cluster_keeps_the_done_lines(cluster, files: dict[str, Path]) -> None:
    local = (files["folder"] / "reward-local.jsonl").read_bytes()
    lines = local.splitlines(keepends=True)
    out = files["folder"] / "reward-resumed.jsonl"
    out.write_bytes(b"".join(lines[:37]) + lines[37][:20])  # a run stopped while writing line 38
    # its record of the input and settings, which --resume checks: the local run's, the same run
    sidecar = files["folder"] / "reward-local.jsonl.run.json"
    (files["folder"] / "reward-resumed.jsonl.run.json").write_bytes(sidecar.read_bytes())
    run = _vaora(
        "reward",
        "--input",
        str(files["reward"]),
        "--output",
        str(out),
        "--ray",
        cluster.address,
        "--resume",
        "--quiet",
    )
    assert out.read_bytes() == local
    assert "scored 203 lines (after 37 already there)" in run.stderr


def test_a_worker_killed_mid_batch_loses_nothing(cluster, tmp_path: Path) -> None:
    sim_in, _ = _inputs(tmp_path, 900, seed=2)
    _vaora(
        "simulate",
        "--input",
        str(sim_in),
        "--output",
        str(tmp_path / "local.jsonl"),
        "--workers",
        "1",
        "--quiet",
    )
    out = tmp_path / "ray.jsonl"
    batch = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "service",
            "simulate",
            "--input",
            str(sim_in),
            "--output",
            str(out),
            "--ray",
            cluster.address,
            "--quiet",
        ],
        cwd=ROOT,
        stderr=subprocess.PIPE,
        text=True,
    )
    killed = None
    deadline = time.monotonic() + 240
    while killed is None and batch.poll() is None and time.monotonic() < deadline:
        busy = worker_processes(cluster, "ray::run_chunk")
        if busy:
            killed = busy[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.05)
    _, stderr = batch.communicate(timeout=400)
    assert batch.returncode == 0, stderr[-3000:]
    assert killed is not None, "no chunk was seen running"
    assert out.read_bytes() == (tmp_path / "local.jsonl").read_bytes()


TINY = {"actions_per_task": 4, "tasks_per_shard": 2, "actions_per_block": 4}  # 8 rollouts a shard
SHARDS = 6


def test_expert_cache_on_the_cluster_is_the_local_cache_and_resumes(cluster, tmp_path: Path) -> None:
    from service.pool.ray_cluster import RayExecutor

    local, remote = tmp_path / "local", tmp_path / "ray"
    cache.build(local, jobs=1, max_shards=SHARDS, progress=False, **TINY)
    with RayExecutor(cluster.address) as executor:
        assert executor.workers == 2
        assert (
            cache.build(
                remote, jobs=executor.workers, max_shards=SHARDS, progress=False, executor=executor, **TINY
            )
            == SHARDS
        )
    shards = sorted(p.name for p in local.glob("a*-t*.npy"))
    assert shards == sorted(p.name for p in remote.glob("a*-t*.npy")) and len(shards) == SHARDS
    assert all((local / name).read_bytes() == (remote / name).read_bytes() for name in shards)
    for name in shards[:2]:
        (remote / name).unlink()
    with RayExecutor(cluster.address) as executor:
        assert cache.build(remote, jobs=2, max_shards=SHARDS, progress=False, executor=executor, **TINY) == 2
    assert all((local / name).read_bytes() == (remote / name).read_bytes() for name in shards)


@pytest.fixture
def ray_tmpdir() -> Iterator[str]:
    """A private, short RAY_TMPDIR for a cluster a command starts itself; removed afterwards."""
    folder = tempfile.mkdtemp(prefix="vl", dir="/tmp")
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def test_ray_local_starts_and_stops_its_own_cluster(files: dict[str, Path], ray_tmpdir: str) -> None:
    folder = ray_tmpdir
    out = files["folder"] / "sim-ray-local.jsonl"
    env = {**os.environ, "RAY_TMPDIR": folder}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "service",
            "simulate",
            "--input",
            str(files["sim"]),
            "--output",
            str(out),
            "--ray",
            "local",
            "--quiet",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=400,
        env=env,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert out.read_bytes() == (files["folder"] / "sim-local.jsonl").read_bytes()
    def left() -> list[Path]:
        return [p for p in Path("/proc").iterdir() if p.name.isdigit() and folder.encode() in _cmdline(p)]

    deadline = time.monotonic() + 30  # Ray's processes exit on their own after the driver: wait for it
    while left() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not left(), "processes of the local cluster outlived the command"


def _cmdline(proc: Path) -> bytes:
    try:
        return (proc / "cmdline").read_bytes()
    except OSError:
        return b""


def test_the_shell_snippets_of_docs_scale_run(ray_tmpdir: str) -> None:
    """docs/scale.md's `bash` blocks run as written (its `console` blocks need a cluster of machines)."""
    text = (ROOT / "docs" / "scale.md").read_text()
    blocks = [block.split("```", 1)[0] for block in text.split("```bash\n")[1:]]
    assert blocks, "docs/scale.md has no bash block"
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",
        "RAY_TMPDIR": ray_tmpdir,
    }
    for block in blocks:
        run = subprocess.run(
            ["bash", "-euo", "pipefail", "-c", block],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=400,
            env=env,
        )
        assert run.returncode == 0, f"{block}\n{run.stderr[-3000:]}"
