"""The action cache: a fixed shared action set, shards that match direct rollouts, resume after a kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from expert import cache
from sim.phyre.actions import map_normalized

TINY = {"actions_per_task": 4, "tasks_per_shard": 2, "actions_per_block": 4}  # 8 rollouts a shard
SHARDS = 12  # the killed build writes KEPT of them; the resumed one the rest


def test_action_set_is_fixed_and_inside_the_scene() -> None:
    actions = cache.action_set()
    assert actions.shape == (cache.ACTION_SET_SIZE, 3)
    assert np.array_equal(actions, cache.action_set.__wrapped__())  # same seed, same set
    assert all(map_normalized(a).invalid_reason is None for a in actions[:500])


# The build in the killed process runs its shards on this executor (`cache.build`'s seam for Ray): the
# first KEPT shards are simulated as usual, every later one never finishes. So the process is mid-build,
# with exactly KEPT shards on disk, whenever the kill lands: the test waits for that, not for a time.
KEPT = 2
_STALLING_BUILD = """
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from expert import cache

class Stalling(ThreadPoolExecutor):
    submitted = 0

    def submit(self, fn, *args, **kwargs):
        self.submitted += 1
        return super().submit(fn, *args, **kwargs) if self.submitted <= {kept} else Future()

cache.build(Path({cache_dir!r}), jobs=1, max_shards={shards}, progress=False, executor=Stalling(1),
            actions_per_task={actions_per_task}, tasks_per_shard={tasks_per_shard}, actions_per_block={actions_per_block})
"""


def _build_in_subprocess(cache_dir: Path) -> subprocess.Popen:
    code = _STALLING_BUILD.format(kept=KEPT, cache_dir=str(cache_dir), shards=SHARDS, **TINY)
    return subprocess.Popen([sys.executable, "-c", code], cwd=Path(__file__).parents[1], start_new_session=True)


def _shards(cache_dir: Path) -> dict[str, int]:
    """Finished shard files (an atomic write's temporary file is not one) and their mtimes."""
    return {p.name: p.stat().st_mtime_ns for p in cache_dir.glob("a*-t*.npy") if ".tmp" not in p.name}


def test_resume_after_kill(tmp_path: Path) -> None:
    proc = _build_in_subprocess(tmp_path)
    deadline = time.monotonic() + 120  # importing and two tiny shards; generous for a loaded machine
    while len(_shards(tmp_path)) < KEPT:
        assert proc.poll() is None, f"the build exited ({proc.returncode}) before writing {KEPT} shards"
        assert time.monotonic() < deadline, f"no {KEPT} shards after 120 s"
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _shards(tmp_path)
    assert len(before) == KEPT and proc.returncode == -signal.SIGKILL

    written = cache.build(tmp_path, jobs=1, max_shards=SHARDS, progress=False, **TINY)
    after = {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("a*-t*.npy")}
    assert written == SHARDS - len(before)  # only the missing shards were simulated
    assert all(after[name] == mtime for name, mtime in before.items())  # finished shards kept
    assert len(after) == SHARDS and not cache.pending_shards(tmp_path, **TINY, max_shards=SHARDS)

    loaded = cache.load(tmp_path)
    key = cache.shard_keys(**TINY)[1]  # second shard in fill order
    ids, actions = cache.shard_inputs(key)
    rows = loaded.rows(ids)
    cols = slice(key.action_block * 4, key.action_block * 4 + 4)
    assert np.array_equal(loaded.statuses[rows, cols], cache.simulate_block(ids, actions))
    assert set(np.unique(loaded.statuses)) <= {cache.SOLVED, cache.NOT_SOLVED, cache.INVALID, cache.UNKNOWN}
