"""How often each causal template is true: simulate solved dev rollouts, count the templates of their events.

    nice -n 5 python scripts/outcome_claims.py --dev PATH/phyre_dev.jsonl [--limit N] [--fixture tests/data/claim_outcomes.json]

PATH/phyre_dev.jsonl holds PHYRE actions with the real simulator's status (one JSON object a line:
task_id, action (normalised), status). Prints a Markdown table (docs/outcome.md, "Which claims are true")
and, with --fixture, writes one example outcome per template (and a few more) for the tests.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from sim.claims import ACTION, BLOCK, CHAIN, COLLISION, ROTATION, SUPPORT
from sim.phyre.rollout import simulate

ROWS = [(ACTION, BLOCK), (ACTION, COLLISION), (ACTION, ROTATION), (ACTION, SUPPORT),
        (CHAIN, COLLISION), (CHAIN, BLOCK), (CHAIN, ROTATION)]
TEMPLATE_TEXT = {
    (ACTION, BLOCK): "The [RED BALL] should [DEFLECT\\|BLOCK\\|STOP] the [X] at the contact point [x, y].",
    (ACTION, COLLISION): "The [RED BALL] should [PUSH\\|HIT\\|...] the [X] at ... to push it towards [LEFT\\|RIGHT].",
    (ACTION, ROTATION): "The [RED BALL] should [TILT\\|ROTATE\\|SPIN] the [X BAR] at ... to rotate it [ROT].",
    (ACTION, SUPPORT): "The [RED BALL] should [SUPPORT] the [X BAR] at the contact point [x, y].",
    (CHAIN, COLLISION): "The chain actions cause the [GREEN X] to move [LEFT\\|RIGHT] at point [x, y].",
    (CHAIN, BLOCK): "The chain actions cause the [GREEN X] to be [STOPPED\\|DEFLECTED\\|BLOCKED] at point [x, y].",
    (CHAIN, ROTATION): "The chain actions cause the [GREEN BAR] to move [ROT] at point [x, y].",
}
GIF = 'curl -o t.gif "http://localhost:8000/simulate.gif?env=phyre&task_id={task}&action={action}"'
EXTRA_FIXTURES = 6  # outcomes beyond one per template, for variety in the tests
# Scenes whose truth needs care (docs/outcome.md): coincident identical objects (00013, 00019), bodies
# outside the picture (00020), jars (00005), and a bar pushed without turning (Collision on a bar).
SCENE_FIXTURES = ("00013", "00019", "00020", "00005")


def main(argv: list[str] | None = None) -> int:
    """Simulate the solved rollouts, print the table, optionally write the fixture."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dev", required=True, type=Path, help="phyre_dev.jsonl")
    parser.add_argument("--limit", type=int, default=0, help="at most this many solved rollouts (0: all)")
    parser.add_argument("--fixture", type=Path, default=None, help="write example outcomes here")
    args = parser.parse_args(argv)

    counts: Counter[tuple[str, str]] = Counter()
    directions: Counter[tuple[str, str]] = Counter()
    examples: dict[tuple[str, str], tuple[str, list[float], dict]] = {}
    extra: list[dict] = []
    n = 0
    with args.dev.open(encoding="utf-8") as lines:
        for line in lines:
            row = json.loads(line)
            if row["status"] != "SOLVED":
                continue
            outcome = simulate(row["task_id"], row["action"])
            if not outcome.status or not outcome.status.is_solved():
                continue  # one of the few rollouts our Box2D build does not reproduce
            n += 1
            true: set[tuple[str, str]] = set()
            for event in outcome.events:
                families, dirs = event.truth(outcome.env)
                true.update((event.subject, f) for f in families)
                if COLLISION in families:
                    directions.update((event.subject, d) for d in dirs)
            counts.update(true)
            for key in true:
                if key not in examples:
                    examples[key] = (row["task_id"], row["action"], outcome.to_dict())
            if len(extra) < EXTRA_FIXTURES and n % 97 == 1:
                extra.append(outcome.to_dict())
            template = row["task_id"][:5]
            if template in SCENE_FIXTURES and template not in examples:
                examples[template] = (row["task_id"], row["action"], outcome.to_dict())  # type: ignore[index]
            bar_push = any(e.subject == ACTION and e.target.endswith("BAR") and COLLISION in e.truth(outcome.env)[0]
                           and e.rotation is None for e in outcome.events)
            if bar_push and "bar push" not in examples:
                examples["bar push"] = (row["task_id"], row["action"], outcome.to_dict())  # type: ignore[index]
            if args.limit and n >= args.limit:
                break

    print(f"{n} solved rollouts simulated\n")
    print("| template | true in | example task, action (normalised) | GIF |")
    print("| --- | --- | --- | --- |")
    for key in ROWS:
        share = f"{counts[key] / max(n, 1):.1%} ({counts[key]})"
        if key in examples:
            task, action, _ = examples[key]
            act = ",".join(f"{v:.4f}" for v in action)
            print(f"| {key[0]} {key[1]}: `{TEMPLATE_TEXT[key]}` | {share} | `{task}`, `[{act}]` | "
                  f"`{GIF.format(task=task, action=act)}` |")
        else:
            print(f"| {key[0]} {key[1]}: `{TEMPLATE_TEXT[key]}` | {share} | none in this set | |")
    print("\nCollision directions true (share of rollouts):",
          ", ".join(f"{s} {d} {c / max(n, 1):.1%}" for (s, d), c in sorted(directions.items())))
    if args.fixture is not None:
        keys = [*ROWS, *SCENE_FIXTURES, "bar push"]
        outcomes = [examples[key][2] for key in keys if key in examples] + extra  # type: ignore[index]
        args.fixture.write_text(json.dumps(outcomes, indent=1) + "\n", encoding="utf-8")
        print(f"wrote {len(outcomes)} outcomes to {args.fixture}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
