"""No silent engine: every cache records the engine that simulated it and refuses to mix two."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from expert import cache, near
from expert.engine import EngineMismatch, engine_identity, engine_tag
from sim.phyre.tasks import all_task_ids

TINY = {"actions_per_task": 4, "tasks_per_shard": 2, "actions_per_block": 4}
ROOT = Path(__file__).parents[1]


def test_a_new_cache_records_the_running_engine(tmp_path: Path) -> None:
    assert cache.build(tmp_path, jobs=1, max_shards=1, progress=False, **TINY) == 1
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["engine"] == engine_identity()
    assert meta["engine"]["engine"] == "native"  # the default engine, with its build
    assert {"package", "source", "box2d", "build"} <= set(meta["engine"])


def test_a_cache_of_another_build_is_refused(tmp_path: Path) -> None:
    cache.build(tmp_path, jobs=1, max_shards=1, progress=False, **TINY)
    meta = json.loads((tmp_path / "meta.json").read_text())
    meta["engine"] = {**meta["engine"], "build": "0" * 16}
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(EngineMismatch, match="mixing engines"):
        cache.build(tmp_path, jobs=1, max_shards=2, progress=False, **TINY)
    assert len(list(tmp_path.glob("a*-t*.npy"))) == 1  # nothing was added


def test_shards_without_an_engine_record_are_refused(tmp_path: Path) -> None:
    np.save(tmp_path / "a000-t000.npy", np.full((2, 4), cache.NOT_SOLVED, np.int8))
    with pytest.raises(EngineMismatch, match="unknown"):
        cache.claim(tmp_path)


def test_loading_refuses_a_shard_of_another_engine(tmp_path: Path) -> None:
    cache.claim(tmp_path)
    np.savez(tmp_path / "x00-t000.npz", rows=np.zeros(1, np.int32), cols=np.zeros(1, np.int32),
             statuses=np.ones(1, np.int8), q=np.ones(1), engine=np.array("engine=pybox2d | package=box2d 2.3.10"))
    with pytest.raises(EngineMismatch, match="must not mix"):
        cache.load(tmp_path)


def _build_with(env_engine: str, requested: str | None, cache_dir: Path) -> subprocess.CompletedProcess:
    # A machine without the native core runs the pybox2d fallback as `sim.phyre.rollout.ENGINE`.
    code = (f"import sim.phyre.rollout as r; r.ENGINE = r.make_engine({env_engine!r}); "
            f"from pathlib import Path; from expert import cache; "
            f"cache.build(Path({str(cache_dir)!r}), jobs=1, max_shards=1, progress=False, engine={requested!r}, "
            f"actions_per_task=4, tasks_per_shard=2, actions_per_block=4)")
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_the_pybox2d_fallback_builds_only_when_named(tmp_path: Path) -> None:
    refused = _build_with("pybox2d", None, tmp_path / "a")
    assert refused.returncode != 0 and "--engine pybox2d" in refused.stderr
    assert not list((tmp_path / "a").glob("*.npy"))
    named = _build_with("pybox2d", "pybox2d", tmp_path / "b")
    assert named.returncode == 0, named.stderr
    assert json.loads((tmp_path / "b" / "meta.json").read_text())["engine"]["engine"] == "pybox2d"
    # ...and the native core then refuses to add to that cache.
    with pytest.raises(EngineMismatch):
        cache.claim(tmp_path / "b")


def test_near_shards_record_their_engine_and_match_direct_rollouts(tmp_path: Path) -> None:
    cache.claim(tmp_path)
    block = np.full((25, 128), cache.NOT_SOLVED, np.int8)
    block[3, 7] = cache.SOLVED  # a centre (its true outcome does not matter to the draw)
    np.save(tmp_path / "a000-t000.npy", block)
    assert near.build(tmp_path, per_task=6, progress=False) == 1
    data = np.load(tmp_path / "n00-t000.npz")
    assert str(data["engine"]) == engine_tag()
    assert (data["rows"] == 3).all() and np.allclose(data["centre"], cache.action_set()[7])
    assert set(np.round(data["sigma"], 3)) <= set(near.SIGMAS)
    assert np.array_equal(data["statuses"], cache.statuses_of(all_task_ids()[3], data["actions"]))
    pairs = near.load_near(tmp_path)
    assert len(pairs.rows) == 6 and np.array_equal(pairs.actions, data["actions"])
    assert near.build(tmp_path, per_task=6, progress=False) == 0  # resumable: nothing left to do
