"""Multi-turn GRPO with TRL: the policy attempts a puzzle, reads what its action did, and tries again.

Each rollout is a K-attempt episode of one task: the policy calls the `attempt` tool with its full
answer, TRL appends the service's feedback as the tool's answer, the policy generates again; the
episode ends at the first solve or after K attempts, and its `/feedback` episode reward (gated and
grounding, GDPO-normalised) is the rollout's reward. With a reward service running:

    vaora-client dataset --url http://127.0.0.1:8000 --env phyre --split cross1 --out data --format trl
    python clients/examples/trl_multiturn/train.py --data data/trl/cross1-train \
        --model Qwen/Qwen3-VL-2B-Instruct --turns 3 --url http://127.0.0.1:8000 --expert-split cross1

The model needs a tool-calling chat template TRL can parse (Qwen2.5/3, Qwen3-VL, Llama 3.1, ...; see
TRL's "Agent Training" docs). tests/test_client_trl_multiturn.py runs `build_trainer` with a tiny model.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from datasets import Dataset, load_from_disk
from trl import GRPOConfig, GRPOTrainer
from vaora_client.trl_multiturn import episode_factory, episode_reward_funcs


def build_trainer(
    model: Any,
    dataset: Dataset,
    *,
    url: str,
    turns: int = 3,
    expert_split: str | None = None,
    processing_class: Any = None,
    **config: Any,
) -> GRPOTrainer:
    """A GRPOTrainer whose rollouts are `turns`-attempt episodes scored by the service at `url`.

    Args:
        model: A model id or a loaded model (a tool-calling chat model).
        dataset: Rows with `prompt`, `task_id`, `env` (and optionally `turns`, each row's K).
        url: The reward service.
        turns: K for rows without a `turns` column.
        expert_split: The shipped expert that gives p (use the split's own, e.g. `cross1`).
        processing_class: The tokenizer or processor, when `model` is not an id.
        **config: `GRPOConfig` fields, over the defaults below.
    """
    args = GRPOConfig(
        **{
            "output_dir": "out-multiturn",
            # TRL stops its tool loop after this many tool calls: one per attempt.
            "max_tool_calling_iterations": turns,
            "max_completion_length": 4096,  # every turn's answer and feedback share this budget
            "num_generations": 8,
            "per_device_train_batch_size": 8,
            "multi_objective_aggregation": "normalize_then_sum",  # GDPO over gated and grounding
            "reward_weights": [1.0, 1.0],
            **config,
        }
    )
    return GRPOTrainer(
        model=model,
        args=args,
        train_dataset=dataset,
        processing_class=processing_class,
        reward_funcs=episode_reward_funcs(("gated", "grounding")),
        environment_factory=episode_factory(url=url, turns=turns, expert_split=expert_split),
    )


def main(argv: Sequence[str] | None = None) -> None:
    """Train from the command line (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="a `vaora-client dataset --format trl` folder")
    parser.add_argument("--model", required=True)
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--turns", type=int, default=3, help="K, attempts per episode (1..16)")
    parser.add_argument("--expert-split", help="the shipped expert's split (cross1..cross3, full)")
    parser.add_argument("--output-dir", default="out-multiturn")
    parser.add_argument("--max-steps", type=int, default=-1)
    args = parser.parse_args(argv)
    trainer = build_trainer(
        args.model, load_from_disk(args.data), url=args.url, turns=args.turns, expert_split=args.expert_split,
        output_dir=args.output_dir, max_steps=args.max_steps,
    )
    trainer.train()


if __name__ == "__main__":
    main()
