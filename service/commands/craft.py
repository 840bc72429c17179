"""`vaora craft answer|generate|baselines`: CRAFT questions answered on our rollouts, a new set, chance levels."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def _jsonl(path: Path) -> list[dict]:
    import gzip

    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def _answer(args: argparse.Namespace) -> int:
    from sim.craft.questions import answer_all

    if (args.scenes is None) == (args.records is None):
        print("vaora craft answer: give exactly one of --scenes (simulate them) or --records", file=sys.stderr)
        return 2
    questions = _jsonl(args.questions)
    if args.records is not None:
        records = _jsonl(args.records)
    else:
        from sim.craft.simulate import simulate_scene_line
        from sim.errors import SimError

        wanted = {int(q.get("video_index", -1)) for q in questions}
        records = []
        for line in _jsonl(args.scenes):
            if int(line.get("video_index", -1)) in wanted:
                try:
                    records.append(simulate_scene_line(line))
                except (SimError, KeyError, TypeError, ValueError) as exc:  # one bad scene fails its questions
                    print(f"vaora craft answer: video {line.get('video_index')}: {exc}", file=sys.stderr)
    results = answer_all(records, questions)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    with args.output.open("w", encoding="utf-8") as out:
        for q, r in zip(questions, results, strict=True):
            out.write(json.dumps({"question": q.get("question"), **r.to_dict()}) + "\n")
    agree = sum(r.agree for r in results)
    errors = sum(r.error is not None for r in results)
    print(f"answered {len(results)} questions: {agree} agree with the given answers, {errors} errors",
          file=sys.stderr)
    return 0


def _generate(args: argparse.Namespace) -> int:
    from sim.craft.questions.build import BuildConfig, finish, run_videos, scene_lines

    config = BuildConfig(output=args.output, seed=args.seed, videos=args.videos,
                         perturbations=args.perturbations, per_category=args.per_category,
                         balanced=not args.no_balance)
    log = (lambda s: print(s, file=sys.stderr)) if args.verbose else (lambda s: None)
    if args.records is not None:  # questions on given rollouts (e.g. CRAFT's own): no physics here
        records = {int(r["video_index"]): r for r in _jsonl(args.records)}
        scenes = [{"video_index": v, "simulation_id": r["simulation_id"],
                   "scene_spec": r["original"]["scene_states"][0]["scene"]} for v, r in sorted(records.items())]
        new = run_videos(config, scenes, lambda spec, v, sid: records[v], log=log)
    else:
        from sim.craft.generate import scene_line
        from sim.craft.simulate import simulate_record

        def simulate(spec: Any, v: int, sid: int) -> Any:
            return simulate_record(spec, video_index=v, simulation_id=sid)

        new = run_videos(config, scene_lines(config, scene_line), simulate, log=log)
    stats = finish(config)
    print(json.dumps({"new_videos": new, **{k: stats[k] for k in ("videos", "videos_used")},
                      "set": {c: v["questions"] for c, v in stats["set"].items()}}))
    return 0


def _baselines(args: argparse.Namespace) -> int:
    from sim.craft.questions.baselines import baseline_table, format_table

    table = baseline_table(_jsonl(args.questions))
    print(format_table(table) if args.table else json.dumps(table))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `vaora craft` and its subcommands."""
    craft = subparsers.add_parser("craft", help="CRAFT VQA: answer, generate, baselines (docs/craft.md)")
    sub = craft.add_subparsers(dest="craft_command", required=True)

    answer = sub.add_parser("answer", help="answer CRAFT questions on our rollouts of their scene specs")
    answer.add_argument("--scenes", type=Path, help="scenes.jsonl: video_index, simulation_id, scene_spec")
    answer.add_argument("--records", type=Path, help="simulations.jsonl instead of --scenes (no physics)")
    answer.add_argument("--questions", type=Path, required=True, help="questions.jsonl (program per question)")
    answer.add_argument("--output", type=Path, required=True)
    answer.set_defaults(func=_answer)

    gen = sub.add_parser("generate", help="make an evaluation set: scenes, rollouts, questions, CRAFT's filters")
    gen.add_argument("--seed", type=int, required=True)
    gen.add_argument("--videos", type=int, default=100, help="videos to make (round-robin over 20 scene types)")
    gen.add_argument("--output", type=Path, required=True, help="folder; rerun the same command to resume")
    gen.add_argument("--records", type=Path, help="question these rollouts (simulations.jsonl) instead")
    gen.add_argument("--perturbations", type=int, default=0, help="CRAFT's noise sieve re-runs (CRAFT: 3)")
    gen.add_argument("--per-category", type=int, default=1000, help="questions sampled per category")
    gen.add_argument("--no-balance", action="store_true", help="skip CRAFT's answer balancing")
    gen.add_argument("--verbose", action="store_true")
    gen.set_defaults(func=_generate)

    base = sub.add_parser("baselines", help="blind baselines per category (chance levels) of a question set")
    base.add_argument("--questions", type=Path, required=True)
    base.add_argument("--table", action="store_true", help="a Markdown table instead of JSON")
    base.set_defaults(func=_baselines)

