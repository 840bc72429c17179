"""Batch jobs on a Ray cluster: the lines of a JSONL file as Ray tasks, answered in input order.

The command keeps what makes its output: `to_job(line)` (decided on the driver, as the local run
does), the per-item function run on the cluster, and `record(line, result)` (again on the driver).
Only the transport differs from the local pool, so the bytes written are the same.

A window of lines is read ahead; its jobs are grouped by `key` (env, task) and cut into chunks, so that
one Ray task handles the items of one task and its worker loads that task once per chunk. Each worker
process preloads once (the command's initializer) and then serves many chunks. A worker that dies is
Ray's to retry (`max_retries`); a chunk that still fails is split into single items, so that only the
item that kills its worker ends with an error, the others are answered.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from service.pool.ray_cluster import cluster_cpus, connect, disconnect, ray_module

WINDOW_LINES = 4096  # lines read ahead and grouped by task (at least 4 chunks per CPU are in flight)
CHUNK_ITEMS = 64  # most items in one Ray task
MAX_RETRIES = 2  # reruns of a task whose worker died, by Ray, before its items are tried one by one
WORKER_CRASHED = "worker_crashed"
NOT_READY = "not_ready"


@dataclass(frozen=True)
class Work:
    """What runs on the cluster: as `WorkerPool` takes it (module-level, picklable functions)."""

    fn: Callable[[Any], Any]
    error_value: Callable[[str, str], Any]
    initializer: Callable[..., Any] | None = None
    initargs: tuple[Any, ...] = ()
    prepare: Callable[[list[Any]], None] | None = None


_PRELOADED: list[Any] = []  # in a worker process: (initializer, initargs) it preloaded, and the outcome


def run_chunk(work: Work, jobs: list[Any]) -> list[Any]:
    """In a Ray worker: preload once per process, then one result per job (errors as values)."""
    from service.pool.worker import answers, preload

    wanted = (work.initializer, work.initargs)
    if not _PRELOADED or _PRELOADED[0] != wanted:
        _PRELOADED[:] = [wanted, preload(work.initializer, work.initargs)]
    kind, info = _PRELOADED[1]
    if kind != "ready":
        return [work.error_value(NOT_READY, f"the worker could not preload: {info}")] * len(jobs)
    return list(answers(jobs, work.fn, work.error_value, work.prepare))


def chunks_by_key(keys: list[Hashable], size: int = CHUNK_ITEMS) -> list[list[int]]:
    """Indices grouped by key (in key order) and cut into chunks of at most `size`.

    A key's items stay in one chunk when they fit; small groups share a chunk.
    """
    groups: dict[Hashable, list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    out: list[list[int]] = []
    current: list[int] = []
    for key in sorted(groups, key=str):
        group = groups[key]
        if len(current) + len(group) > size:
            if current:
                out.append(current)
            current = []
            while len(group) > size:
                out.append(group[:size])
                group = group[size:]
        current = current + group
    if current:
        out.append(current)
    return out


@dataclass(eq=False)
class _Window:
    lines: list[str]
    jobs: list[Any]  # a job, or the command's own error value for a line that is not one
    results: list[Any]
    waiting: int = 0


class _Runner:
    def __init__(self, work: Work, bar: Any) -> None:
        ray = ray_module()
        self.ray = ray
        self.bar = bar
        self.work = work
        self.work_ref = ray.put(work)
        self.task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(run_chunk)
        self.flying: dict[Any, tuple[_Window, list[int]]] = {}

    def submit(self, window: _Window, runnable: list[int], key: Callable[[Any], Hashable]) -> None:
        """Send a window's runnable jobs as chunks of one task's items."""
        window.waiting = len(runnable)
        for chunk in chunks_by_key([key(window.jobs[i]) for i in runnable]):
            self._send(window, [runnable[i] for i in chunk])

    def _send(self, window: _Window, indices: list[int]) -> None:
        ref = self.task.remote(self.work_ref, [window.jobs[i] for i in indices])
        self.flying[ref] = (window, indices)

    def wait_one(self) -> None:
        """Take in every chunk that finished (waiting for at least one)."""
        done, _ = self.ray.wait(list(self.flying), num_returns=1)
        done, _ = (
            self.ray.wait(list(self.flying), num_returns=len(self.flying), timeout=0) if done else ([], [])
        )
        for ref in done:
            window, indices = self.flying.pop(ref)
            try:
                results = self.ray.get(ref)
            except self.ray.exceptions.RayError as exc:
                if len(indices) > 1:  # find the item that kills its worker: retry them one by one
                    for i in indices:
                        self._send(window, [i])
                    continue
                results = [self.work.error_value(WORKER_CRASHED, _crash_message(exc))]
            for i, result in zip(indices, results, strict=True):
                window.results[i] = result
            window.waiting -= len(indices)
            self.bar.update(len(indices))


def _crash_message(exc: Exception) -> str:
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"the worker running this item died {MAX_RETRIES + 1} times ({type(exc).__name__}: {first[:200]})"


def run_lines(
    lines: Iterable[str],
    emit: Callable[[str, Any], None],
    *,
    to_job: Callable[[str], Any],
    is_job: Callable[[Any], bool],
    key: Callable[[Any], Hashable],
    work: Work,
    address: str,
    bar: Any,
) -> int:
    """Answer each line on the cluster at `address`; `emit(line, result)` in input order.

    `to_job(line)` runs on the driver: a job for `work.fn`, or (when `is_job` says not) the line's
    own result (its error). Returns the number of lines answered.
    """
    connected = connect(address)
    try:
        runner = _Runner(work, bar)
        ahead = max(2, -(-4 * cluster_cpus() * CHUNK_ITEMS // WINDOW_LINES))  # windows in flight
        done = 0
        queue: deque[_Window] = deque()
        for block in _blocks(lines, WINDOW_LINES):
            jobs = [to_job(line) for line in block]
            runnable = [i for i, job in enumerate(jobs) if is_job(job)]
            window = _Window(block, jobs, list(jobs))  # a line that is no job answers itself
            bar.update(len(block) - len(runnable))
            runner.submit(window, runnable, key)
            queue.append(window)
            while len(queue) >= ahead:
                done += _emit_first(queue, runner, emit)
        while queue:
            done += _emit_first(queue, runner, emit)
        return done
    finally:
        disconnect(connected)


def _emit_first(queue: deque[_Window], runner: _Runner, emit: Callable[[str, Any], None]) -> int:
    window = queue[0]
    while window.waiting:
        runner.wait_one()
    queue.popleft()
    for line, result in zip(window.lines, window.results, strict=True):
        emit(line, result)
    return len(window.lines)


def _blocks(lines: Iterable[str], size: int) -> Iterator[list[str]]:
    block: list[str] = []
    for line in lines:
        block.append(line)
        if len(block) == size:
            yield block
            block = []
    if block:
        yield block
