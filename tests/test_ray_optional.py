"""The Ray backend is optional: nothing in the default install imports ray, and asking for it without
the extra is a clear error. Also its pure parts (chunking by task, resuming an output), which run here
without Ray."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from service.commands.resume import resume_point, skip_answered
from service.pool.ray_batch import chunks_by_key

ROOT = Path(__file__).resolve().parents[1]
LINES = [
    json.dumps({"env": "phyre", "task_id": "00000:000", "action": [0.1 * i, 0.8, 0.3], "id": i})
    for i in range(8)
]


def _python(code: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def test_the_default_install_never_imports_ray(tmp_path: Path) -> None:
    source = tmp_path / "in.jsonl"
    source.write_text("\n".join(LINES) + "\n")
    code = f"""
import sys
from service.http.app import build_pool, create_app
from service.commands.main import build_parser, main
from service.settings import Settings
import service.pool.ray_batch, service.pool.ray_cluster, service.pool.ray_pool, service.commands.expert  # importable, yet no ray
build_parser()
create_app(Settings())
assert main(["simulate", "--input", {str(source)!r}, "--output", {str(tmp_path / "out.jsonl")!r},
             "--workers", "1", "--quiet"]) == 0
pool = build_pool(Settings(workers=1))
print("ray" in sys.modules, type(pool).__name__)
"""
    run = _python(code)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["False", "WorkerPool"]


def test_without_the_extra_ray_is_a_clear_error(tmp_path: Path) -> None:
    source = tmp_path / "in.jsonl"
    source.write_text("\n".join(LINES) + "\n")
    code = f"""
import sys
sys.modules["ray"] = None  # as if Ray were not installed: `import ray` raises ImportError
from service.commands.main import main
print(main(["simulate", "--input", {str(source)!r}, "--output", {str(tmp_path / "out.jsonl")!r}, "--ray", "local"]))
print(main(["reward", "--input", {str(source)!r}, "--output", {str(tmp_path / "out2.jsonl")!r}, "--ray"]))
print(main(["serve", "--backend", "ray", "--ray-address", "local"]))
"""
    run = _python(code)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["2", "2", "2"]
    assert run.stderr.count("pip install 'vaora-service[ray]'") == 3
    assert "Traceback" not in run.stderr


def test_workers_and_ray_together_are_refused(tmp_path: Path) -> None:
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "service",
            "simulate",
            "--input",
            "-",
            "--output",
            "-",
            "--workers",
            "2",
            "--ray",
            "local",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        input="",
    )
    assert run.returncode == 2 and "--workers" in run.stderr


@given(st.lists(st.integers(0, 6), max_size=300), st.integers(1, 20))
def test_chunks_hold_every_item_once_and_keep_a_task_together(keys: list[int], size: int) -> None:
    chunks = chunks_by_key(keys, size)
    assert sorted(i for chunk in chunks for i in chunk) == list(range(len(keys)))
    assert all(0 < len(chunk) <= size for chunk in chunks)
    for key in set(keys):
        holding = [chunk for chunk in chunks if any(keys[i] == key for i in chunk)]
        if keys.count(key) <= size:
            assert len(holding) == 1  # a task that fits in a chunk is loaded by one worker, once
        else:
            assert all(all(keys[i] == key for i in chunk) for chunk in holding[1:-1])


def test_resume_point_cuts_a_torn_line(tmp_path: Path) -> None:
    out = tmp_path / "out.jsonl"
    assert resume_point(out) == 0 and resume_point("-") == 0
    out.write_bytes(b'{"a": 1}\n{"a": 2}\n{"a"')
    assert resume_point(out) == 2
    assert out.read_bytes() == b'{"a": 1}\n{"a": 2}\n'
    assert list(skip_answered(["x\n", "\n", "y\n", "  \n", "z\n", "w\n"], 2)) == ["z\n", "w\n"]


def test_local_resume_gives_the_whole_run(tmp_path: Path) -> None:
    source = tmp_path / "in.jsonl"
    source.write_text("\n".join(LINES[:3]) + "\n\n" + "\n".join(LINES[3:]) + "\n")
    full, part = tmp_path / "full.jsonl", tmp_path / "part.jsonl"
    base = [
        sys.executable,
        "-m",
        "service",
        "simulate",
        "--input",
        str(source),
        "--workers",
        "1",
        "--quiet",
    ]
    subprocess.run([*base, "--output", str(full)], cwd=ROOT, check=True, timeout=120)
    lines = full.read_bytes().splitlines(keepends=True)
    part.write_bytes(b"".join(lines[:4]) + lines[4][:10])
    # the record --resume checks (input bytes and settings): the full run's, the same run
    (tmp_path / "part.jsonl.run.json").write_bytes((tmp_path / "full.jsonl.run.json").read_bytes())
    run = subprocess.run(
        [*base, "--output", str(part), "--resume"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    assert part.read_bytes() == full.read_bytes()
    assert "simulated 4 lines (after 4 already there)" in run.stderr
