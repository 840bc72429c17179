"""CRAFT fidelity: our replays of CRAFT's dev set against the outputs of CRAFT's own simulator.

Usage: python benchmarks/fidelity_craft.py [--reference DIR] [--limit N] [--no-answers]

The dev set (`scenes.jsonl`, `simulations.jsonl`, `questions.jsonl` in $VAORA_CRAFT_REFERENCE,
default ../shared/reference/craft beside the checkout) holds CRAFT's scene specs at step 0 and, for
each, CRAFT's original output and every object-removal variation. We replay each spec and each
variation (`sim.craft.simulate.simulate_scene_line`) and report, per scene type and overall:
  - event-graph agreement: the same nodes (type, step, objects) in the same order; also the same
    multiset of events whatever the order; event ids are never compared (heap addresses upstream);
  - scene-state agreement: every field of every object at the last step equal;
  - enables/prevents agreement (entries compared through the events they name);
  - answer agreement of every dev question, per category, by the question engine
    (`sim.craft.questions.answer_all`) run on our records, next to the same engine on CRAFT's records.
Each disagreeing output is classed by how far it departs: other order only, other steps only
(`timing`: what a chaotic drift does first) or other events. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.craft.compare import OutputAgreement, compare_records, event_keys  # noqa: E402
from sim.craft.reference import read_jsonl, reference_dir, reference_file  # noqa: E402
from sim.craft.simulate import simulate_scene_line  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
AIM_ANSWERS = 0.97  # the project's aim: answer agreement overall


def _commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _kind(a: OutputAgreement, ours: dict, theirs: dict) -> str:
    """'same'; 'order' (same events, other order); 'timing' (the same events by type and objects,
    some at other steps: how a chaotic drift looks); 'events' (other events: other outcomes)."""
    if a.same_events and a.same_end_state:
        return "same"
    if a.same_event_set:
        return "order"

    def coarse(output: dict) -> list[tuple]:
        return sorted((t, tuple(sorted(o))) for t, _, o in event_keys(output))

    return "timing" if coarse(ours) == coarse(theirs) else "events"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reference", type=Path, default=None, help="CRAFT reference folder")
    parser.add_argument("--limit", type=int, default=None, help="only the first N videos")
    parser.add_argument("--no-answers", action="store_true", help="skip answer agreement")
    args = parser.parse_args()
    folder = args.reference or reference_dir()
    scenes = list(read_jsonl(reference_file("scenes.jsonl", folder)))[: args.limit]
    stored = {s["video_index"]: s for s in read_jsonl(reference_file("simulations.jsonl", folder))}

    started = time.perf_counter()
    ours: dict[int, dict] = {}
    per_type: dict[int, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    kinds: dict[str, int] = defaultdict(int)
    for scene in scenes:
        video = scene["video_index"]
        record = simulate_scene_line(scene)
        ours[video] = record
        theirs = stored[video]
        a = compare_records(record, theirs)
        row = per_type[scene["simulation_id"]]
        outputs = [("original", a.original, record["original"], theirs["original"])]
        outputs += [(k, v, record["variations"][k], theirs["variations"][k]) for k, v in a.variations.items()]
        for _, agreement, mine, ref in outputs:
            row["outputs"] += 1
            row["same_events"] += agreement.same_events
            row["same_event_set"] += agreement.same_event_set
            row["same_end_state"] += agreement.same_end_state
            kinds[_kind(agreement, mine, ref)] += 1
        row["videos"] += 1
        row["same_enables"] += a.same_enables
        row["same_prevents"] += a.same_prevents
        row["same_variation_keys"] += a.same_variation_keys
    seconds = time.perf_counter() - started

    print(f"{'type':>4} {'videos':>6} {'outputs':>7} {'events':>7} {'as set':>7} {'end st':>7} {'enables':>7} {'prevents':>8}")
    totals: dict[str, int] = defaultdict(int)
    for sid in sorted(per_type):
        row = per_type[sid]
        for k, v in row.items():
            totals[k] += v
        print(f"{sid:>4} {row['videos']:>6} {row['outputs']:>7} {row['same_events']:>7} {row['same_event_set']:>7} "
              f"{row['same_end_state']:>7} {row['same_enables']:>7} {row['same_prevents']:>8}")
    print(f" all {totals['videos']:>6} {totals['outputs']:>7} {totals['same_events']:>7} {totals['same_event_set']:>7} "
          f"{totals['same_end_state']:>7} {totals['same_enables']:>7} {totals['same_prevents']:>8}")
    print("disagreements by kind:", dict(kinds))

    answers = None
    if not args.no_answers:
        answers = _answers(folder, scenes, ours, stored)
    summary = {
        "benchmark": "fidelity_craft", "videos": totals["videos"], "outputs": totals["outputs"],
        "same_events": totals["same_events"], "same_event_set": totals["same_event_set"],
        "same_end_state": totals["same_end_state"], "same_enables": totals["same_enables"],
        "same_prevents": totals["same_prevents"], "kinds": dict(kinds), "answers": answers,
        "seconds": round(seconds, 2), "machine": platform.machine(), "python": platform.python_version(),
        "box2d": _box2d(), "commit": _commit(),
    }
    print(json.dumps(summary))
    ok = totals["same_events"] == totals["outputs"]
    if answers is not None:
        ok = ok and answers["ours"]["overall"]["rate"] >= AIM_ANSWERS
    return 0 if ok else 1


def _box2d() -> str:
    import craft_native

    return ".".join(map(str, craft_native.BOX2D_VERSION)) + f" (polygons up to {craft_native.MAX_POLYGON_VERTICES})"


def _answers(folder: Path, scenes: list[dict], ours: dict[int, dict], stored: dict[int, dict]) -> dict | None:
    """Answer agreement of every dev question on our records and on CRAFT's, per category."""
    try:
        from sim.craft.questions import agreement, answer_all
    except ImportError:  # the question engine is not in this checkout
        print("answers: sim.craft.questions not available; event agreement only")
        return None
    videos = set(ours)
    questions = [q for q in read_jsonl(reference_file("questions.jsonl", folder)) if q["video_index"] in videos]
    kept = {(q["video_index"], q["question_index"]) for q in questions if q.get("kept_after_postprocess")}
    out = {}
    for name, records in (("ours", list(ours.values())), ("crafts", [stored[v] for v in ours])):
        results = answer_all(records, questions)
        out[name] = agreement(results)
        if name == "ours":  # the pool CRAFT's dataset is drawn from (after its post-process)
            out["ours_kept"] = agreement([r for r in results if (r.video_index, r.question_index) in kept])
    print(f"{'category':>15} {'questions':>9} {'ours':>8} {'CRAFT records':>13} {'kept':>6} {'ours':>8}")
    order = ("descriptive", "counterfactual", "enable", "cause", "prevent", "overall")
    for category in sorted(out["ours"], key=lambda c: order.index(c) if c in order else len(order)):
        a, b, k = out["ours"][category], out["crafts"][category], out["ours_kept"].get(category)
        kept_cols = f"{int(k['questions']):>6} {k['rate']:>8.2%}" if k else ""
        print(f"{category:>15} {int(a['questions']):>9} {a['rate']:>8.2%} {b['rate']:>13.2%} {kept_cols}")
    return out


if __name__ == "__main__":
    raise SystemExit(main())
