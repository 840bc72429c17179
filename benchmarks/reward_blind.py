"""What the strongest blind policy we can write earns, as a share of the honest completion, for every preset.

Usage: nice -n 5 python benchmarks/reward_blind.py --dev PATH/phyre_dev.jsonl [--every 8]

The blind policy sees the picture only coarsely: each object's name and the 3x3 scene cell it is in
(coincident copies look like one object), and its own action; never pixels, sizes or the rollout.
- scene: one line per object it sees, at its true label, the label cell's centre moved 1 px per
  earlier object of the same name and cell (so no two lines repeat), and the typical size of its
  shape over PHYRE's tasks (BALL 13, BAR 90, JAR 51 px, the medians);
- causal: the ball falls, so it guesses the first object under the action (same cell column, nearest
  below, else the nearest) is hit at the action's x and the top of that object's cell: DEFLECTed when
  it is BLACK or PURPLE (static), ROTATEd CLOCKWISE when it is a bar, else PUSHed away from the action;
  and the green object moving away from the action, at its cell's centre;
- placement: the WHOLE SCENE label of its own action (exact by construction), and its label relative
  to the two nearest objects, each guessed as a box of the typical size at its cell's centre;
- action: the same action, so the gate p is the same for both.
Each preset gets the variant (causal: none, the first contact, the chain, both; placement: the whole
scene alone, or with the two guesses) with the best mean score under it, chosen on the same rollouts
(a fixed policy, the most favourable to the blind side). Prints one JSON line per preset (honest and
blind means of r_G, r_C, r_P, gated and score, the blind share of each, the variant) and then the
markdown table of docs/reward.md.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from service.vaora import REWARD_PRESETS, REWARD_VERSION, parse, score_reasoning  # noqa: E402
from service.vaora.honest import honest_completion, number  # noqa: E402
from service.vaora.parse import SECTIONS  # noqa: E402
from sim.coords import IMAGE_SIZE  # noqa: E402
from sim.labels import LABEL_CELLS, WHOLE_SCENE, relative_label, scene_label  # noqa: E402
from sim.outcome import Outcome  # noqa: E402
from sim.phyre.rollout import simulate  # noqa: E402

P = 0.5  # the same gate for both completions
TYPICAL_SIZE = {"BALL": 13.0, "BAR": 90.0, "JAR": 51.0}  # medians over PHYRE's visible objects, px
BAR_THICKNESS = 8.0  # median bar bbox height, px
PARTS = ("r_grounding", "collision", "placement", "gated", "score")
CAUSAL = ("none", "contact", "chain", "both")
PLACEMENT = ("scene", "guesses")


def _cell_centre(label: str) -> tuple[float, float]:
    col, row = LABEL_CELLS[label]
    cell = IMAGE_SIZE / 3
    return (col + 0.5) * cell, (row + 0.5) * cell


def _seen(outcome: Outcome) -> list[tuple[str, str, float, float]]:
    """What the blind side sees: (name, label, x, y) per object, x, y its cell's centre moved 1 px
    per earlier object of the same name and cell; coincident copies once."""
    out, shown, per_cell = [], set(), {}
    for o in outcome.objects:
        if (o.name, o.x, o.y, o.size) in shown:
            continue
        shown.add((o.name, o.x, o.y, o.size))
        k = per_cell.get((o.name, o.label), 0)
        per_cell[(o.name, o.label)] = k + 1
        x, y = _cell_centre(o.label)
        out.append((o.name, o.label, x + k, y))
    return out


def _size(name: str) -> float:
    return TYPICAL_SIZE.get(name.split()[-1], 20.0)


def _box(name: str, x: float, y: float) -> tuple[float, float, float, float]:
    half = _size(name) / 2
    tall = BAR_THICKNESS / 2 if name.endswith("BAR") else half
    return x - half, y - tall, x + half, y + tall


def blind_completion(outcome: Outcome, causal: str = "both", placement: str = "guesses") -> str:
    """The blind policy's completion (module docstring), one variant."""
    seen = _seen(outcome)
    scene = [f"[{n}] is at [{lab}] [{number(round(x))}, {number(round(y))}] with size [{number(_size(n))}]"
             for n, lab, x, y in seen]
    action = outcome.action
    ax, ay = (action.x, action.y) if action else (128.0, 128.0)
    lines = []
    if causal in ("contact", "both") and seen:
        col = LABEL_CELLS[scene_label(ax, ay)][0]
        below = [s for s in seen if LABEL_CELLS[s[1]][0] == col and s[3] >= ay - IMAGE_SIZE / 6]
        name, _, tx, ty = min(below or seen, key=lambda s: (s[2] - ax) ** 2 + (s[3] - ay) ** 2)
        point = f"[{number(round(ax))}, {number(round(ty - IMAGE_SIZE / 6))}]"
        if name.split()[0] in ("BLACK", "PURPLE"):
            lines.append(f"The [RED BALL] should [DEFLECT] the [{name}] at the contact point {point}.")
        elif name.endswith("BAR"):
            lines.append(f"The [RED BALL] should [ROTATE] the [{name}] at the contact point {point} to rotate it "
                         f"[CLOCKWISE].")
        else:
            away = "RIGHT" if tx >= ax else "LEFT"
            lines.append(f"The [RED BALL] should [PUSH] the [{name}] at the contact point {point} to push it "
                         f"towards [{away}].")
    green = next((s for s in seen if s[0].startswith("GREEN")), None)
    if causal in ("chain", "both") and green is not None:
        away = "RIGHT" if green[2] >= ax else "LEFT"
        lines.append(f"The chain actions cause the [{green[0]}] to move [{away}] at point "
                     f"[{number(round(green[2]))}, {number(round(green[3]))}].")
    places = [f"[RED BALL] is located at the [{scene_label(ax, ay)}] of the [{WHOLE_SCENE}]."]
    if placement == "guesses":
        near = sorted({s[0]: s for s in reversed(seen)}.values(), key=lambda s: (s[2] - ax) ** 2 + (s[3] - ay) ** 2)
        for name, _, x, y in near[:2]:
            places.append(f"[RED BALL] is located at the [{relative_label(ax, ay, _box(name, x, y))}] of the [{name}].")
    bodies = {"scene_answer": "\n".join(scene), "causal_actions_answer": "\n".join(lines),
              "placement_answer": "\n".join(places),
              "action": "" if action is None else f"[{number(action.x)}, {number(action.y)}, {number(action.r)}]"}
    return "\n".join(f"<{s}>\n{bodies.get(s, '(reasoning)')}\n</{s}>" for s in SECTIONS)


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _outcomes(dev: Path, every: int) -> list[Outcome]:
    out, k = [], 0
    with dev.open(encoding="utf-8") as lines:
        for line in lines:
            row = json.loads(line)
            if row["status"] != "SOLVED":
                continue
            k += 1
            if k % every == 0:
                out.append(simulate(row["task_id"], row["action"]))
    return out


def _means(texts: list, outcomes: list[Outcome], preset: str) -> dict[str, float]:
    sums = dict.fromkeys(PARTS, 0.0)
    for reasoning, outcome in zip(texts, outcomes, strict=True):
        b = score_reasoning(reasoning, outcome, P, preset=preset)
        for part in PARTS:
            sums[part] += getattr(b, part)
    return {part: value / len(outcomes) for part, value in sums.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dev", required=True, type=Path, help="phyre_dev.jsonl")
    parser.add_argument("--every", type=int, default=8, help="take every n-th solved rollout")
    args = parser.parse_args()
    outcomes = _outcomes(args.dev, args.every)
    honest = [parse(honest_completion(o)) for o in outcomes]
    variants = {(c, p): [parse(blind_completion(o, c, p)) for o in outcomes]
                for c, p in itertools.product(CAUSAL, PLACEMENT)}
    rows = []
    for preset in REWARD_PRESETS:
        mean_h = _means(honest, outcomes, preset)
        scored = {v: _means(texts, outcomes, preset) for v, texts in variants.items()}
        best = max(scored, key=lambda v: scored[v]["score"])
        mean_b = scored[best]
        share = {p: round(mean_b[p] / mean_h[p], 3) if mean_h[p] else None for p in PARTS}
        rows.append((preset, mean_h, mean_b, share))
        print(json.dumps({
            "benchmark": "reward_blind", "preset": preset, "rollouts": len(outcomes), "p": P,
            "variant": {"causal": best[0], "placement": best[1]},
            "honest": {p: round(v, 4) for p, v in mean_h.items()},
            "blind": {p: round(v, 4) for p, v in mean_b.items()}, "blind_share": share,
            "load_avg_1m": round(os.getloadavg()[0], 2), "reward_version": REWARD_VERSION, "commit": _commit(),
        }))
    print("\n| preset | r_G | r_C | r_P | gated | score |\n|---|---|---|---|---|---|")
    for preset, mean_h, mean_b, share in rows:
        cells = [f"{100 * share[p]:.1f}%" if share[p] is not None else "—" for p in PARTS]
        print(f"| `{preset}` | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
