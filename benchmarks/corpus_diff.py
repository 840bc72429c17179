"""Do two checkouts answer a corpus alike? /simulate and /reward items through `vaora simulate|reward`.

Usage:
    python benchmarks/corpus_diff.py write CORPUS_DIR [--items 300]
    python benchmarks/corpus_diff.py run CORPUS_DIR OUT_DIR            (with this checkout's code)
    python benchmarks/corpus_diff.py diff OUT_A OUT_B

`write` makes the corpus (fixed seed): `--items` /simulate lines on tasks of all 25 templates (random
normalised actions, pixel actions, some out of range or overlapping a body, a few malformed lines) and
as many /reward lines (the load benchmark's full completion with those actions, a completion without an
action, one with a malformed action; experts `sim`, `none` and, for a tenth, the learned `dqn`). `run`
answers both files with `vaora simulate` and `vaora reward` (2 workers) and as one batch each through
`POST /simulate` and `POST /reward` of a server it starts, into OUT_DIR; run it once per
checkout (e.g. `PYTHONPATH=OTHER_CHECKOUT python OTHER_CHECKOUT/benchmarks/corpus_diff.py run ...`).
`diff` compares the two outputs line by line as JSON values (every number exactly) and prints one JSON
line with the count of lines that differ; it exits 1 when any does.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SEED = 20261219
COMPLETION = (
    "<scene_reasoning>The green ball must reach the blue ball.</scene_reasoning>\n<scene_answer>\n"
    "[GREEN BALL] is at [BOTTOM] [90, 196] with size [15].\n[BLUE BALL] is at [BOTTOM-RIGHT] [192, 188] with "
    "size [31].\n</scene_answer>\n<causal_actions_reasoning>Push it right.</causal_actions_reasoning>\n"
    "<causal_actions_answer>\n[RED BALL] will PUSH the [GREEN BALL] to the RIGHT at [90, 181].\n"
    "[GREEN BALL] will move RIGHT.\n</causal_actions_answer>\n<placement_reasoning>Above it."
    "</placement_reasoning>\n<placement_answer>\n[RED BALL] is located at the [TOP-LEFT] of the [GREEN BALL].\n"
    "[RED BALL] is located at the [TOP] of the [WHOLE SCENE].\n</placement_answer>\n<action>\n{action}\n</action>"
)


def write(folder: Path, items: int) -> None:
    """The corpus: simulate.jsonl and reward.jsonl."""
    sys.path.insert(0, str(ROOT))
    from sim.phyre.tasks import all_task_ids

    rng = np.random.default_rng(SEED)
    ids = all_task_ids()  # 100 a template, in template order
    simulate, reward = [], []
    for i in range(items):
        task = ids[100 * (i % 25) + int(rng.integers(0, 100))]
        kind = i % 10
        if kind < 5:
            item = {"task_id": task, "action": [round(float(v), 6) for v in rng.random(3)]}
        elif kind < 8:
            item = {"task_id": task, "action": [int(rng.integers(0, 256)), int(rng.integers(0, 256)),
                                                int(rng.integers(2, 33))], "action_space": "pixel"}
        elif kind == 8:
            item = {"task_id": task, "action": [float(rng.random()), 1.5, 0.5]}  # out of range
        else:
            item = {"task_id": task, "action": [0.5, 0.5]} if i % 20 == 9 else {"task": task}  # malformed
        simulate.append({"id": i, **item})
        x, y, r = int(rng.integers(0, 256)), int(rng.integers(0, 256)), int(rng.integers(2, 33))
        action = f"[{x}, {y}, {r}]" if kind < 8 else ("no action here" if kind == 8 else "[12, 40]")
        expert = "dqn" if i % 10 == 3 else ("none" if i % 10 == 7 else "sim")
        reward.append({"id": i, "task_id": task, "expert": expert, "completion": COMPLETION.format(action=action)})
    folder.mkdir(parents=True, exist_ok=True)
    for name, lines in (("simulate", simulate), ("reward", reward)):
        (folder / f"{name}.jsonl").write_text("".join(json.dumps(line) + "\n" for line in lines))


def run(corpus: Path, out: Path) -> None:
    """Both files through this checkout's `vaora simulate` and `vaora reward`, and as one batch each
    through its `POST /simulate` and `POST /reward` (a server it starts)."""
    out.mkdir(parents=True, exist_ok=True)
    for name in ("simulate", "reward"):
        subprocess.run([sys.executable, "-m", "service", name, "--workers", "2", "--input", str(corpus / f"{name}.jsonl"),
                        "--output", str(out / f"{name}.jsonl"), "--overwrite", "--quiet"], check=True, cwd=ROOT)
    import httpx

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from load import start_server

    url, server = start_server(2, "sim")
    try:
        for name in ("simulate", "reward"):
            items = [{k: v for k, v in json.loads(line).items() if k != "id"}
                     for line in (corpus / f"{name}.jsonl").read_text().splitlines()]
            results = httpx.post(f"{url}/{name}", json={"items": items}, timeout=600).json()["results"]
            (out / f"http_{name}.jsonl").write_text("".join(json.dumps(r) + "\n" for r in results))
    finally:
        server.terminate()
        server.wait(60)


def diff(a: Path, b: Path) -> int:
    """Lines whose JSON values differ, per file; prints one JSON line."""
    result: dict = {"benchmark": "corpus_diff", "a": str(a), "b": str(b)}
    differ = 0
    for name in ("simulate", "reward", "http_simulate", "http_reward"):
        if not (a / f"{name}.jsonl").exists():
            continue
        left = [json.loads(line) for line in (a / f"{name}.jsonl").read_text().splitlines()]
        right = [json.loads(line) for line in (b / f"{name}.jsonl").read_text().splitlines()]
        bad = [i for i, (x, y) in enumerate(zip(left, right, strict=True)) if x != y]
        result[name] = {"lines": len(left), "differ": len(bad), "first": bad[:5],
                        "errors": sum("error" in x for x in left)}
        differ += len(bad)
    result["differ"] = differ
    print(json.dumps(result))
    return differ


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    w = sub.add_parser("write")
    w.add_argument("corpus", type=Path)
    w.add_argument("--items", type=int, default=300)
    r = sub.add_parser("run")
    r.add_argument("corpus", type=Path)
    r.add_argument("out", type=Path)
    d = sub.add_parser("diff")
    d.add_argument("a", type=Path)
    d.add_argument("b", type=Path)
    args = parser.parse_args()
    if args.what == "write":
        write(args.corpus, args.items)
    elif args.what == "run":
        run(args.corpus, args.out)
    else:
        sys.exit(1 if diff(args.a, args.b) else 0)


if __name__ == "__main__":
    main()
