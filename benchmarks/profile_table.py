"""Where the CPU of a profiled run goes: py-spy's raw (collapsed) stacks as a table by part.

Usage: python benchmarks/profile_table.py PROFILE.txt [--ms-per-sample 5] [--markdown]

PROFILE.txt is what `py-spy record --format raw --subprocesses -r RATE` writes: one line per distinct
stack, `process A;process B;frame;frame;... COUNT`. py-spy samples threads blocked in a system call too
(its idle test does not see them here), so a sample whose innermost frame waits (WAITS: poll, a pipe's
read or write, a lock, the event loop's select) is "waiting"; any other is put in the first part (in
the order of PARTS) one of whose patterns some frame of its stack contains, and counted per process
role (the API or CLI process, a pool worker). Samples with no Python frame are "native/idle".
Prints one JSON line (or a Markdown table with --markdown): samples, share and milliseconds per part.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

# Innermost frames of a thread that waits rather than works.
WAITS = ("Connection._poll (", "wait (multiprocessing/connection", "Connection._recv (", "Connection._send (",
         "Condition.wait (", "Event.wait (", "select (selectors", "_wait_for_tstate_lock (", "Thread.join (",
         "sleep (", "BaseSelectorEventLoop._read_from_self (", "Queue.get (",
         "Runner.run (asyncio/runners.py",  # uvloop's loop, in C: waiting on its sockets
         "_worker (concurrent/futures/thread.py")  # an executor thread waiting for work
WAITING = "waiting (poll, pipe read/write, locks, select)"
# (part, patterns): the first part with a pattern in some frame of a stack takes the sample.
PARTS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("start-up: imports", ("_find_and_load (", "_call_with_frames_removed (")),
    ("start-up: worker preload", ("init_worker (", "preload (service/pool")),
    ("physics (native core)", ("NativeEngine.rollouts (",)),
    ("outcome: built from the trace", ("build_outcome (", "outcome_of (sim/phyre/rollout.py")),
    ("outcome: action check", ("map_action (", "occluded_body (", "load_scene (")),
    ("outcome: JSON value (to_dict)", ("to_dict (sim/outcome.py", "outcome_value (", "_event_dict (")),
    ("reward: parse the completion", ("parse (service/vaora", "prepare_chunk (")),
    ("reward: score", ("score_reasoning (", "truth_of (", "reward_value (")),
    ("expert p", ("p_success (",)),
    ("hand-off: pickle + pipe", ("_ConnectionBase.send (", "_ConnectionBase.recv (", "Connection._recv",
                                 "Connection._send", "_ForkingPickler")),
    ("JSON decode", ("loads (json", "raw_decode (", "orjson.loads", "line_job (", "echo (")),
    ("JSON encode", ("dumps (json", "iterencode (", "render (service/http", "to_json", "encode (json")),
    ("request validation (edge)", ("validate (service/http/strict", "model_validate (", "read_jobs (",
                                   "items_of (", "reward_job (", "decode (service/http/edge")),
    ("pool: queue and slots", ("service/pool/",)),
    ("HTTP server (uvicorn, starlette)", ("uvicorn/", "starlette/", "fastapi/", "h11", "httptools")),
    ("asyncio loop", ("asyncio/",)),
)


def role(process: str, frames: list[str] = ()) -> str:  # type: ignore[assignment]
    """What a sampled process is: a pool worker, a body decoder (both spawned children) or the main process."""
    if "spawn_main" in process or "multiprocessing-fork" in process:
        return "decoder" if any("service/http/decoder.py" in f for f in frames) else "worker"
    return "main"


def table(path: Path) -> dict[str, Counter[str]]:
    """Samples per (role, part)."""
    out: dict[str, Counter[str]] = {}
    for line in path.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        frames = stack.split(";")
        processes = [f for f in frames if f.startswith("process ")]
        python = [f for f in frames if not f.startswith("process ")]
        who = role(processes[-1], python) if processes else "main"
        part = "native/idle (no Python frame)" if not python else "other Python"
        if python and any(w in python[-1] for w in WAITS):
            part = WAITING
        else:
            for name, patterns in PARTS:
                if any(p in frame for frame in python for p in patterns):
                    part = name
                    break
        out.setdefault(who, Counter())[part] += int(count)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile", type=Path)
    parser.add_argument("--ms-per-sample", type=float, default=5.0, help="1000 / py-spy's --rate")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()
    counts = table(args.profile)
    if not args.markdown:
        print(json.dumps({who: {part: [n, round(n * args.ms_per_sample)] for part, n in c.most_common()}
                          for who, c in counts.items()}))
        return
    for who, c in counts.items():
        total = sum(c.values())
        print(f"\n{who}: {total} samples, {total * args.ms_per_sample / 1000:.2f} s\n")
        print("| part | ms | share |\n|---|---:|---:|")
        for part, n in c.most_common():
            print(f"| {part} | {n * args.ms_per_sample:.0f} | {100 * n / total:.1f}% |")


if __name__ == "__main__":
    main()
