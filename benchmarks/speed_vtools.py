"""Virtual Tools full-length rollouts per second on one core, over all 18 Original levels.

Usage: python benchmarks/speed_vtools.py [--per-level 10] [--repeats 3]
                                         [--reference-node NODE --tool-games TOOL_GAMES_CHECKOUT]

Actions: random legal placements (fixed seed), `--per-level` per level spread over the three tools.
"Full length" means 200 game steps of 0.1 s (2,200 sub-steps of 0.01 s) with no stop on success,
as the original engine's throughput is usually quoted; "service" is `VToolsEnvironment.simulate`,
which stops on success and extracts the Outcome ("service_chipmunk_js_engine": the same with the
optional chipmunk-js engine, when node is installed; its CPU time is node's, not counted here). The reference is the original Chipmunk-JS engine
(tool-games PhysicsGaming under node) on the same placements, when a checkout is given.
Prints one JSON line with min and median wall seconds of the repeats and rollouts/s, and the
CPU-time rate (process_time; run under `taskset -c N` for one core).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pymunk  # noqa: E402

from sim.vtools import TOOL_NAMES, VToolsEnvironment  # noqa: E402
from sim.vtools.levels import all_levels, task_ids  # noqa: E402
from sim.vtools.scenes import scene  # noqa: E402
from sim.vtools.tools import placement_error, tool_body  # noqa: E402
from sim.vtools.world import PymunkEngine, max_steps  # noqa: E402

SEED = 20261214
REFERENCE = r"""
module.paths.push(process.argv[3]);
var pg = require('PhysicsGaming'); var fs = require('fs');
var levels = JSON.parse(fs.readFileSync(process.argv[4])).original;
var items = JSON.parse(fs.readFileSync(process.argv[2])); var repeats = +process.argv[5];
var times = [];
for (var r = 0; r < repeats; r++) {
  var t0 = process.hrtime.bigint();
  items.forEach(function(it) {
    var L = JSON.parse(JSON.stringify(levels[it[0]])); var w = L.world;
    w.objects.PLACED = {type: 'Compound', color: 'blue', density: 1, polys: L.tools[it[1]].map(
      function(p) { return p.map(function(v) { return [v[0] + it[2], v[1] + it[3]]; }); })};
    var g = pg.loadFromDict(w); for (var i = 0; i < 200; i++) g.step(0.1);
  });
  times.push(Number(process.hrtime.bigint() - t0) / 1e9);
}
console.log(JSON.stringify(times));
"""


def sample(per_level: int) -> list[tuple[str, str, float, float]]:
    """Random legal placements, `per_level` per Original level, tools in turn (fixed seed)."""
    rng = np.random.default_rng(SEED)
    out = []
    for task in task_ids("original"):
        n = 0
        while n < per_level:
            x, y = (float(v) for v in rng.uniform(0, 600, 2))
            tool = TOOL_NAMES[n % 3]
            if placement_error(task, tool, x, y) is None:
                out.append((task, tool, x, y))
                n += 1
    return out


def time_full(items: list, repeats: int) -> list[float]:
    """Seconds per pass, every rollout the full 200 steps: the goal's duration is set to infinity,
    so the goal rule still runs after every step but never ends a rollout early."""
    engine = PymunkEngine()
    scenes = {}
    for task in {t for t, *_ in items}:
        sc = scene(task)
        rule = replace(sc.extra["rule"], duration=math.inf)
        scenes[task] = replace(sc, extra={**sc.extra, "rule": rule})
    times = []
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        for task, tool, x, y in items:
            sc = scenes[task]
            engine.rollout(sc, tool_body(sc, task, tool, x, y), max_steps(), 0)
        times.append((time.perf_counter() - start, time.process_time() - cpu))
    return times


def time_service(items: list, repeats: int, engine: str = "pymunk") -> list[float]:
    """Seconds per pass through the public API (stops on success, Outcome extracted)."""
    env = VToolsEnvironment(engine)
    times = []
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        for task, tool, x, y in items:
            env.simulate(task, [x, y], "world", tool)
        times.append((time.perf_counter() - start, time.process_time() - cpu))
    return times


def time_reference(node: str, tool_games: Path, items: list, repeats: int) -> list[float]:
    """Seconds per pass of the original engine (full 200 steps), in a node subprocess."""
    modules = tool_games / "environment" / "pyGameWorld" / "node_modules"
    with tempfile.TemporaryDirectory() as tmp:
        levels = Path(tmp, "levels.json")  # the Original levels as read from VAORA_VTOOLS_LEVELS
        levels.write_text(json.dumps({"original": {
            name: {"world": lv.world, "tools": lv.tools} for name, lv in all_levels().items()
            if lv.split == "original"}}))
        shim = Path(tmp, "node_modules", "color-convert")  # main.js requires it, never calls it
        shim.mkdir(parents=True)
        (shim / "index.js").write_text("module.exports = {};\n")
        Path(tmp, "items.json").write_text(json.dumps(items))
        Path(tmp, "ref.js").write_text(f"module.paths.push({json.dumps(str(Path(tmp, 'node_modules')))});\n" + REFERENCE)
        out = subprocess.run([node, str(Path(tmp, "ref.js")), str(Path(tmp, "items.json")), str(modules),
                              str(levels), str(repeats)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _stats(times: list, n: int) -> dict:
    """Wall and CPU seconds (CPU time is what one core gives when the machine is shared)."""
    wall = [t[0] if isinstance(t, tuple) else t for t in times]
    out = {"min_s": min(wall), "median_s": statistics.median(wall), "rollouts_per_s": n / statistics.median(wall)}
    if all(isinstance(t, tuple) for t in times):
        cpu = [t[1] for t in times]
        out.update({"cpu_min_s": min(cpu), "cpu_rollouts_per_s": n / min(cpu)})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-level", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--reference-node", default=None)
    parser.add_argument("--tool-games", type=Path, default=None)
    args = parser.parse_args()
    items = sample(args.per_level)
    time_service(items[:18], 1)  # warm the level caches
    result = {
        "benchmark": "speed_vtools",
        "rollouts": len(items),
        "levels": len(task_ids("original")),
        "full_length": _stats(time_full(items, args.repeats), len(items)),
        "service": _stats(time_service(items, args.repeats), len(items)),
        "machine": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "pymunk": pymunk.version,
        "chipmunk": pymunk.chipmunk_version,
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                 cwd=Path(__file__).resolve().parents[1]).stdout.strip(),
    }
    if shutil.which("node"):
        time_service(items[:18], 1, "chipmunk-js")  # start node, warm its JIT
        wall = [t[0] for t in time_service(items, args.repeats, "chipmunk-js")]  # CPU time is node's
        result["service_chipmunk_js_engine"] = _stats(wall, len(items))
    if args.reference_node and args.tool_games:
        result["reference_chipmunk_js"] = _stats(
            time_reference(args.reference_node, args.tool_games, items, args.repeats), len(items)
        )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
