"""How many typical 1-2 KB completions per second one core parses and scores with the VAORA rewards.

Usage: python benchmarks/reward_speed.py [--n 2000] [--repeats 7] [--against 23a2ef9] [--rounds 2]

Prints one JSON line: completions/s from the min and the median of the repeats (wall clock, and CPU
time of the timing process, which a busy shared machine does not inflate), for parse + score and for
parse alone, beside a reference (one tag regex pass over the same texts, the floor any parser pays),
with the completion sizes, the 1-minute load average, machine, Python version, reward version and
commit. Parse + score is timed twice: with the two outcomes shared by every completion (a GRPO group,
the per-worker outcome cache), and with a distinct Outcome object per completion (nothing derived
from an outcome can be reused). Fixed seed, public API only; the target is >= 10,000
completions/s/core.

`--against REV` times the same completions through the code of another revision in the same run
(its `service/vaora` and `sim` from `git archive`), alternating with this tree's in `--rounds`
subprocesses so both see the same machine load, and reports the ratios of CPU-time rates (this tree
over REV, at the min of the repeats), and REV's 1 MB times beside this tree's. The default is
23a2ef9, the last vaora-reward/2.0 code.

It also times 1 MB completions (the default cap), min of the repeats, wall and CPU ms: the paper's
trace with 1 MB of reasoning; 1 MB of one malformed scene line repeated; and 1 MB of distinct
malformed scene lines that each go the slow way through the token matcher to their end (the worst
case we know).
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import random
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "23a2ef9"  # the last vaora-reward/2.0 code (c61ec00: the last 1.0 code)
SEED = 0  # fixed inputs
P = 0.5  # the gate: any fixed p costs the same
TRACES = ROOT / "tests" / "data" / "paper_traces"
LABELS = ["TOP-LEFT", "TOP", "TOP-RIGHT", "LEFT", "CENTER", "RIGHT", "BOTTOM-LEFT", "BOTTOM", "BOTTOM-RIGHT"]
_NUMBER = re.compile(r"\[(\d+), (\d+)\]")
_TAG = re.compile(r"</?[a-z_]+>")
_SCENE_LABEL = re.compile(r"is at \[[A-Za-z-]+\]")
ONE_MB = 1_000_000
_HOSTILE_LINE = "[A B C D E F G H I J K L] is at [TOP TOP TOP] [1, 1, 1, 1]\n"
# Each line different and nearly a scene line, so it is read to its end by the token matcher.
_DISTINCT_LINE = "[A B C D E F G H I J K] is at [TOP] [{}, 1] with size [1] [2]\n"


def completions(n: int, rng: random.Random) -> list[tuple[str, dict[str, Any]]]:
    """`n` variants of the paper's two traces, each with its outcome's JSON form: numbers jittered,
    labels changed, some lines broken, reasoning cut so the texts are 1-2 KB."""
    pairs = []
    for name in ("phyre", "vtools"):
        text = (TRACES / f"{name}.txt").read_text()
        pairs.append((text, json.loads((TRACES / f"{name}_outcome.json").read_text())))
    out = []
    for k in range(n):
        text, outcome = pairs[k % 2]
        text = _NUMBER.sub(lambda m: f"[{int(m[1]) + rng.randint(-9, 9)}, {int(m[2]) + rng.randint(-9, 9)}]",
                           text)
        text = _SCENE_LABEL.sub(lambda m: f"is at [{rng.choice(LABELS)}]", text, count=1)
        if rng.random() < 0.2:
            text = text.replace("</scene_answer>", "[PINK BALL] is at the left, roughly\n</scene_answer>")
        if rng.random() < 0.2:
            text = text.replace("</causal_actions_answer>", "It will roll away.\n</causal_actions_answer>")
        # Cut each reasoning section to a random share so sizes spread over 1-2 KB.
        for section in ("scene_reasoning", "causal_actions_reasoning", "placement_reasoning"):
            head, _, rest = text.partition(f"<{section}>")
            body, _, tail = rest.partition(f"</{section}>")
            text = f"{head}<{section}>{body[: rng.randint(80, 420)]}\n</{section}>{tail}"
        out.append((text, outcome))
    return out


def long_completions() -> dict[str, tuple[str, dict[str, Any]]]:
    """1 MB completions: long reasoning before the paper's answer, and a flood of malformed scene lines."""
    text = (TRACES / "phyre.txt").read_text()
    outcome = json.loads((TRACES / "phyre_outcome.json").read_text())
    reasoning = "the ball rolls to the right. " * ((ONE_MB - len(text)) // 29)
    hostile = "<scene_answer>\n" + _HOSTILE_LINE * ((ONE_MB - 40) // len(_HOSTILE_LINE)) + "</scene_answer>"
    distinct = "".join(_DISTINCT_LINE.format(k) for k in range(ONE_MB // len(_DISTINCT_LINE)))
    distinct = "<scene_answer>\n" + distinct[: distinct.rindex("\n", 0, ONE_MB - 40) + 1] + "</scene_answer>"
    return {"reasoning_1mb": (text.replace("<scene_reasoning>", "<scene_reasoning>" + reasoning), outcome),
            "hostile_scene_lines_1mb": (hostile, outcome),
            "distinct_malformed_scene_lines_1mb": (distinct, outcome)}


def per_item_seconds(fn: Callable[[], None], n: int, repeats: int,
                     setup: Callable[[], None] | None = None) -> tuple[list[float], list[float]]:
    """Wall and CPU (process) seconds per item of each repeat of `fn`, which processes `n` items;
    `setup` runs untimed before each repeat.

    CPU time is what one core spends; on a shared machine wall time also counts waiting for the core.
    """
    wall, cpu = [], []
    for _ in range(repeats):
        if setup is not None:
            setup()
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append((time.perf_counter() - start) / n)
        cpu.append((time.process_time() - start_cpu) / n)
    return wall, cpu


def measure(n: int, repeats: int, long: bool) -> dict[str, Any]:
    """Time this process's `service.vaora` (whichever source root is first on sys.path)."""
    from service.vaora import REWARD_VERSION, parse, score
    from sim.outcome import Outcome

    raw = completions(n, random.Random(SEED))
    shared = {id(o): Outcome.from_dict(o) for _, o in raw}  # the two outcomes, one object each
    items = [(t, shared[id(o)]) for t, o in raw]
    fresh: list[tuple[str, Outcome]] = []
    texts = [t for t, _ in raw]

    def new_outcomes() -> None:  # a distinct object per completion, new each repeat: nothing kept helps
        fresh[:] = [(t, Outcome.from_dict(o)) for t, o in raw]

    def run_score() -> None:
        for text, outcome in items:
            score(text, outcome, P)

    def run_fresh() -> None:
        for text, outcome in fresh:
            score(text, outcome, P)

    def run_parse() -> None:
        for text in texts:
            parse(text)

    def run_reference() -> None:
        for text in texts:
            _TAG.findall(text)

    run_score()  # warm up
    out: dict[str, Any] = {
        "reward_version": REWARD_VERSION,
        "parse_and_score": per_item_seconds(run_score, n, repeats),
        "parse_and_score_fresh_outcomes": per_item_seconds(run_fresh, n, repeats, new_outcomes),
        "parse_only": per_item_seconds(run_parse, n, repeats),
        "reference_tag_regex": per_item_seconds(run_reference, n, repeats),
        "mean_chars": round(statistics.mean(len(t) for t in texts)),
        "min_chars": min(len(t) for t in texts), "max_chars": max(len(t) for t in texts),
    }
    if long:
        out["long"] = {}
        for name, (text, data) in long_completions().items():
            outcome = Outcome.from_dict(data)
            wall, cpu = per_item_seconds(lambda t=text, o=outcome: score(t, o, P), 1, max(3, repeats // 2))
            out["long"][name] = {"chars": len(text), "ms_min": round(min(wall) * 1e3, 2),
                                 "cpu_ms_min": round(min(cpu) * 1e3, 2)}
    return out


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _rates(wall: list[float], cpu: list[float]) -> dict[str, float]:
    return {"per_s_at_min": round(1 / min(wall)), "per_s_at_median": round(1 / statistics.median(wall)),
            "us_min": round(min(wall) * 1e6, 2), "us_median": round(statistics.median(wall) * 1e6, 2),
            "cpu_per_s_at_min": round(1 / min(cpu)), "cpu_per_s_at_median": round(1 / statistics.median(cpu))}


def _export(rev: str, into: Path) -> None:
    """The reward code of `rev` (service/vaora, sim) under `into`, from `git archive`."""
    tar = subprocess.run(["git", "archive", rev, "service/__init__.py", "service/vaora", "sim"], cwd=ROOT,
                         capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as archive:
        archive.extractall(into, filter="data")


def _worker(root: Path, args: argparse.Namespace, long: bool) -> dict[str, Any]:
    """`measure` in a fresh interpreter whose imports come from `root`."""
    command = [sys.executable, __file__, "--worker", str(root), "--n", str(args.n), "--repeats", str(args.repeats)]
    if long:
        command.append("--long")
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


TIMED = ("parse_and_score", "parse_and_score_fresh_outcomes", "parse_only")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="completions per repeat")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--against", default=BASELINE,
                        help="git revision timed beside this tree in the same run ('' for none)")
    parser.add_argument("--rounds", type=int, default=2, help="alternating subprocesses per side")
    parser.add_argument("--worker", help=argparse.SUPPRESS)  # source root: print measure()'s JSON
    parser.add_argument("--long", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        sys.path.insert(0, args.worker)
        print(json.dumps(measure(args.n, args.repeats, args.long)))
        return
    sides: dict[str, list[dict[str, Any]]] = {"this": [], "against": []}
    with tempfile.TemporaryDirectory() as tmp:
        if args.against:
            _export(args.against, Path(tmp))
        for k in range(args.rounds):
            sides["this"].append(_worker(ROOT, args, long=k == 0))
            if args.against:
                sides["against"].append(_worker(Path(tmp), args, long=k == 0))

    def pooled(side: str, key: str) -> tuple[list[float], list[float]]:
        runs = sides[side]
        return [w for r in runs for w in r[key][0]], [c for r in runs for c in r[key][1]]

    first = sides["this"][0]
    result: dict[str, Any] = {"benchmark": "reward_speed"}
    for key in (*TIMED, "reference_tag_regex"):
        result[key] = _rates(*pooled("this", key))
    result["long"] = first["long"]
    if args.against:
        result["against"] = {"rev": args.against, "reward_version": sides["against"][0]["reward_version"],
                             **{key: _rates(*pooled("against", key)) for key in TIMED},
                             "long": sides["against"][0]["long"]}
        result["cpu_ratio_at_min"] = {key: round(result[key]["cpu_per_s_at_min"]
                                                 / result["against"][key]["cpu_per_s_at_min"], 3) for key in TIMED}
    result.update({
        "n": args.n, "repeats": args.repeats, "rounds": args.rounds, "cores": 1,
        "load_avg_1m": round(os.getloadavg()[0], 2),
        **{key: first[key] for key in ("mean_chars", "min_chars", "max_chars")},
        "machine": platform.machine(), "processor": platform.processor() or platform.platform(),
        "python": platform.python_version(), "reward_version": first["reward_version"], "commit": _commit(),
    })
    print(json.dumps(result))


if __name__ == "__main__":
    main()
