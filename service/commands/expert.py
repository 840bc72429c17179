"""`vaora expert cache|train|eval|blend`: build the action cache, train a checkpoint, evaluate one, blend one."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from expert.cache import DEFAULT_CACHE_DIR

DEFAULT_LOG = Path("runs/expert-train.jsonl")  # git-ignored training log (one JSON line per evaluation)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `expert` parser and its sub-subcommands."""
    parser = subparsers.add_parser("expert", help="the success-probability expert r_DQN")
    sub = parser.add_subparsers(dest="expert_command", required=True)

    p = sub.add_parser("cache", help="simulate the shared action set on every task (resumable)")
    p.add_argument("--actions", type=int, default=256, help="actions per task (multiple of 128)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes")
    p.add_argument("--dir", type=Path, default=DEFAULT_CACHE_DIR)
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="simulate the shards on a Ray cluster, one per CPU ('local', 'auto' or HOST:PORT)")
    p.add_argument("--targeted", type=int, default=0,
                   help="instead: this many actions per task drawn where --proposal puts the answers")
    p.add_argument("--proposal", type=Path, default=None, help="checkpoint whose p is the proposal (--targeted)")
    p.add_argument("--candidates", type=int, default=4096, help="proposal draws from the first N actions of the set")
    p.add_argument("--round", type=int, default=0, help="targeted round (its own shards)")
    p.add_argument("--reverse", action="store_true", help="fill targeted shards from the other end (a 2nd process)")
    p.add_argument("--near", type=int, default=0,
                   help="instead: this many perturbations per task of the solving actions the cache holds")
    p.add_argument("--sigmas", type=float, nargs="+", default=None, metavar="SIGMA",
                   help="--near: the perturbation scales drawn from (default 0.01 0.03 0.05)")
    p.add_argument("--balanced", action="store_true",
                   help="--near: draw centres so each solving region gets about the same share")
    p.add_argument("--away", type=float, default=0.0, metavar="DIST",
                   help="--targeted: only candidates farther than DIST from every solving action the cache holds")
    p.add_argument("--train-tasks-of", default=None, metavar="SPLIT",
                   help="--targeted/--near: only the training tasks of this split (e.g. cross1)")
    p.add_argument("--engine", choices=("native", "pybox2d"), default=None,
                   help="the engine the cache must be built on (default native; pybox2d only when named)")
    p.set_defaults(func=_cache)

    p = sub.add_parser("train", help="train a checkpoint on the cache")
    p.add_argument("--split", default="full", help="full | cross1|cross2|cross3 | within-F | cross-F")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--scenes", type=int, default=16, help="scenes per batch")
    p.add_argument("--actions", type=int, default=64, help="actions per scene in a batch")
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--weight-decay", type=float, default=1e-3)
    p.add_argument("--width", type=int, default=32, help="encoder channels")
    p.add_argument("--hidden", type=int, default=128, help="head width")
    p.add_argument("--eval-every", type=int, default=500)
    p.add_argument("--columns", type=int, default=None, help="cache columns to use (default: all complete)")
    p.add_argument("--no-mirror", action="store_true", help="turn off mirror augmentation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--dir", type=Path, default=DEFAULT_CACHE_DIR)
    p.add_argument("--out", type=Path, default=None, help="checkpoint (default expert/weights/<split>.pt)")
    p.add_argument("--log", type=Path, default=DEFAULT_LOG)
    p.add_argument("--model", choices=("cnn", "stacked"), default="cnn",
                   help="cnn: the pixel model; stacked: object network on top of the pixel model --base")
    p.add_argument("--base", type=Path, default=None, help="pixel checkpoint under a stacked model")
    p.add_argument("--batch", type=int, default=1024, help="pairs per step (stacked)")
    p.add_argument("--template-dropout", type=float, default=0.1,
                   help="share of pairs scored as an unseen template (stacked)")
    p.add_argument("--tie-dropout", action="store_true", help="an unseen template is an unseen task too (stacked)")
    p.set_defaults(func=_train)

    p = sub.add_parser("eval", help="AUCCESS and Pass@1/3/5 of a checkpoint on a split's test tasks")
    p.add_argument("--split", required=True, help="split whose test side is scored (cross1, within-0, ...)")
    p.add_argument("--weights", type=Path, default=None, help="checkpoint (default expert/weights/<split>.pt)")
    p.add_argument("--columns", type=int, default=None, help="candidates per task (default: all complete)")
    p.add_argument("--rank-size", type=int, default=0,
                   help="also rank this many actions of the shared set, simulating uncached attempts (PHYRE: 10000)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes for --rank-size")
    p.add_argument("--mc-tasks", type=int, default=0, help="test tasks for the MC-vs-model agreement (0: skip)")
    p.add_argument("--mc-per-task", type=int, default=4)
    p.add_argument("--mc-k", type=int, default=16)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--dir", type=Path, default=DEFAULT_CACHE_DIR)
    p.add_argument("--update-card", action="store_true", help="write the results into the checkpoint's model card")
    p.set_defaults(func=_eval)

    p = sub.add_parser("blend", help="copy a stacked checkpoint with its logit blended toward the pixel model's")
    p.add_argument("--weights", type=Path, required=True, help="stacked checkpoint to copy")
    p.add_argument("--blend", type=float, required=True, help="weight w of the object network's correction, in [0, 1]")
    p.add_argument("--out", type=Path, required=True, help="where the copy goes (and its card beside it)")
    p.set_defaults(func=_blend)

    p = sub.add_parser("memory", help="copy a stacked checkpoint with a memory of its split's training rollouts")
    p.add_argument("--weights", type=Path, required=True, help="stacked checkpoint (its memory, if any, is replaced)")
    p.add_argument("--split", default="full", help="whose training tasks' rollouts are remembered")
    p.add_argument("--dir", type=Path, default=DEFAULT_CACHE_DIR)
    p.add_argument("--out", type=Path, required=True, help="where the copy goes (and its card beside it)")
    p.set_defaults(func=_memory)


def _cache(args: argparse.Namespace) -> int:
    from expert.engine import EngineMismatch

    try:
        return _build_cache(args)
    except EngineMismatch as exc:
        print(f"expert cache: {exc}", file=sys.stderr)
        return 2


def _build_cache(args: argparse.Namespace) -> int:
    from expert.cache import build

    tasks = None
    if args.train_tasks_of:
        from expert.train import split_sides

        tasks = tuple(split_sides(args.train_tasks_of)[0])
    if args.near:
        from expert import near

        written = near.build(args.dir, args.near, args.jobs, args.round, engine=args.engine, task_ids=tasks,
                             sigmas=tuple(args.sigmas) if args.sigmas else near.SIGMAS, balanced=args.balanced)
        print(json.dumps({"cache": str(args.dir), "near_per_task": args.near, "shards_written": written}))
        return 0
    if args.targeted:
        from expert import targeted

        if args.proposal is None:
            print("--targeted needs --proposal CHECKPOINT", file=sys.stderr)
            return 2
        written = targeted.build(args.proposal, args.dir, args.targeted, args.candidates, args.jobs, args.round,
                                 reverse=args.reverse, engine=args.engine, task_ids=tasks, away=args.away)
        print(json.dumps({"cache": str(args.dir), "targeted_per_task": args.targeted, "shards_written": written}))
        return 0

    if args.ray is not None:
        from service.pool.ray_cluster import RayExecutor

        with RayExecutor(args.ray) as executor:
            written = build(args.dir, args.actions, executor.workers, executor=executor, engine=args.engine)
    else:
        written = build(args.dir, args.actions, args.jobs, engine=args.engine)
    print(json.dumps({"cache": str(args.dir), "actions_per_task": args.actions, "shards_written": written}))
    return 0


def _shown(path: Path) -> str:
    """A path as the checkpoint and its card record it: relative to the working directory when inside it
    (so no machine path is stored), else as given."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _blend(args: argparse.Namespace) -> int:
    from expert.stacked import with_blend

    try:
        with_blend(args.weights, args.out, args.blend)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    card = args.weights.with_suffix(".md")
    if card.exists() and card.resolve() != args.out.with_suffix(".md").resolve():
        note = (f"\n- **Blend**: w = {args.blend} (logit = z_base + w·correction), set by "
                f"`vaora expert blend --weights {args.weights} --blend {args.blend} --out {args.out}`.\n")
        args.out.with_suffix(".md").write_text(card.read_text() + note)
    print(json.dumps({"out": str(args.out), "blend": args.blend}))
    return 0


def _memory(args: argparse.Namespace) -> int:
    import torch

    from expert import memory
    from expert.engine import EngineMismatch
    from expert.weights import load_path
    from expert.stacked import StackedExpert, with_memory

    torch.set_num_threads(1)
    expert = load_path(args.weights, args.split)
    if not isinstance(expert, StackedExpert):
        print(f"{args.weights} is not a stacked checkpoint", file=sys.stderr)
        return 2
    expert.memory = None  # the network's own p is the prior
    try:
        mem, report = memory.from_cache(expert, args.split, args.dir)
    except EngineMismatch as exc:
        print(f"expert memory: {exc}", file=sys.stderr)
        return 2
    meta = json.loads((args.dir / "meta.json").read_text())
    report = {**report, "engine": meta["engine"], "command": "vaora " + " ".join(shlex.quote(a) for a in sys.argv[1:])}
    with_memory(args.weights, args.out, mem, report)
    card = args.weights.with_suffix(".md")
    text = card.read_text().split(MEMORY_NOTE)[0].rstrip("\n") + "\n" if card.exists() else ""
    engine = ", ".join(f"{k} {v}" for k, v in meta["engine"].items())
    note = (f"{MEMORY_NOTE}\n- {report['rollouts']:,} rollouts of {report['tasks']:,} training tasks of `{args.split}` "
            f"(cache `{_shown(args.dir)}`, {report['near_rollouts']:,} near-solution rollouts in it), labelled by "
            f"[{engine}].\n- Each task's kernel fitted by leave-one-out log-loss ({report['tasks_fitted']:,} tasks; "
            f"median bandwidths x / y / r {' / '.join(str(v) for v in report['median_bandwidths'])}, median prior "
            f"{report['median_prior']} rollouts): log-loss {report['loo_logloss_fitted']} vs the network's "
            f"{report['net_logloss']} on those rollouts.\n- Command: `{report['command']}`\n")
    args.out.with_suffix(".md").write_text(text + note)
    print(json.dumps(report))
    return 0


MEMORY_NOTE = "\n## Memory of training rollouts (`expert.memory`)\n"


def _train(args: argparse.Namespace) -> int:
    import torch

    from expert.train import TrainConfig, train

    torch.set_num_threads(args.threads)
    out = args.out or Path(__file__).parent / "weights" / f"{args.split}.pt"
    command = "vaora " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ["expert"] else ""
    if args.model == "stacked":
        from expert.stacked_train import StackedConfig, train_stacked

        base = args.base or Path(__file__).parent / "weights" / f"cnn-{args.split}.pt"
        stacked = StackedConfig(split=args.split, base=_shown(base), steps=args.steps, batch=args.batch, lr=args.lr,
                                weight_decay=args.weight_decay, seed=args.seed,
                                template_dropout=args.template_dropout, tie_dropout=args.tie_dropout)
        meta = train_stacked(stacked, out, args.dir, command=command)
        print(json.dumps({"out": str(out), **meta["data"]}))
        return 0
    config = TrainConfig(split=args.split, steps=args.steps, scenes_per_batch=args.scenes,
                         actions_per_scene=args.actions, lr=args.lr, weight_decay=args.weight_decay,
                         width=args.width, hidden=args.hidden, eval_every=args.eval_every,
                         mirror=not args.no_mirror, columns=args.columns, seed=args.seed)
    meta = train(config, out, args.dir, args.log, command=command)
    print(json.dumps({"out": str(out), **meta["eval"]}))
    return 0


def _eval(args: argparse.Namespace) -> int:
    import torch

    from expert.cache import load
    from expert.eval import evaluate_model, evaluate_oracle, evaluate_random, evaluate_ranked, mc_agreement
    from expert.train import observations, split_sides
    from expert.weights import load_path, weights_path

    torch.set_num_threads(args.threads)
    path = args.weights or weights_path(args.split)
    expert = load_path(path, args.split)
    cache = load(args.dir)
    columns = args.columns or cache.simulated_columns()
    _, test_ids = split_sides(args.split)
    if not test_ids:
        print(f"split {args.split!r} has no test tasks", file=sys.stderr)
        return 2
    obs = observations(args.dir)
    report = {"split": args.split, "weights": str(path), "columns": columns,
              "model": evaluate_model(expert.model, obs, cache, test_ids, columns).to_dict(),
              "random": evaluate_random(cache, test_ids, columns).to_dict(),
              "oracle": evaluate_oracle(cache, test_ids, columns).to_dict()}
    if args.rank_size:
        report["ranked"] = evaluate_ranked(expert.model, obs, cache, test_ids, args.rank_size, args.jobs,
                                           args.dir).to_dict()
    if args.mc_tasks:
        report["mc_agreement"] = mc_agreement(expert, test_ids[:: max(1, len(test_ids) // args.mc_tasks)][:args.mc_tasks],
                                              args.mc_per_task, args.mc_k)
    print(json.dumps(report))
    if args.update_card:
        _update_card(path.with_suffix(".md"), report)
    return 0


CARD_EVAL = "\n## Evaluation (`vaora expert eval`)\n"


def _update_card(card: Path, report: dict) -> None:
    """Replace the card's evaluation section with this report (AUCCESS in %, Pass@k as fractions)."""
    head = card.read_text().split(CARD_EVAL)[0].rstrip("\n") + "\n"
    lines = [f"Test tasks of `{report['split']}`.", "", "| ranker | candidates | AUCCESS | Pass@1 | Pass@3 | Pass@5 |",
             "|---|---|---|---|---|---|"]
    for name in ("ranked", "model", "random", "oracle"):
        if name in report:
            r = report[name]
            lines.append(f"| {name if name != 'model' else 'model (cached only)'} | {r['candidates']} | {r['auccess']} "
                         f"| {r['pass@1']} | {r['pass@3']} | {r['pass@5']} |")
    if "mc_agreement" in report:
        lines += ["", f"MC expert vs this model: {json.dumps(report['mc_agreement'])}"]
    lines += ["", "Command: `vaora " + " ".join(shlex.quote(a) for a in sys.argv[1:]) + "`", ""]
    card.write_text(head + CARD_EVAL + "\n" + "\n".join(lines))
