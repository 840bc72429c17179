"""verl's own agent-loop code drives `VaoraFeedbackAgentLoop` through two-turn episodes on the real server.

Runs where verl is installed (`make test-integrations`). The policy is scripted: verl's agent loop asks an
inference server (vLLM/SGLang, GPU only) for tokens through `server_manager.generate`, so the test hands
`AgentLoopWorker` a scripted server that answers with fixed responses and records every prompt it got.
Everything else is verl's: the example config composed by Hydra as `main_ppo` does, `RLHFDataset` and its
collate function, `AgentLoopWorker` (agent-loop registry, `hydra.utils.instantiate`, Continuous Token
tokenization, post-processing into the training batch).
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import httpx
import pytest

pytest.importorskip("verl", reason="verl runs in `make test-integrations` (.venv-integrations)")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "clients" / "examples" / "verl_multiturn"
TRACE = (ROOT / "tests" / "data" / "paper_traces" / "phyre.txt").read_text()  # solves 00006:166, grounded
TASK = "00006:166"
MISS = "<action>[200, 200, 5]</action>"  # a valid placement that does not solve 00006:166
GARBAGE = '<tool_call>{"name": "push", "arguments": {}}</tool_call> not sure'  # a tool call, no <action>
# Chat template of the tiny model: role markers around each message (verl renders messages with it).
TEMPLATE = (
    "{% for m in messages %}<|{{ m['role'] }}|>{{ m['content'] }}<|end|>{% endfor %}"
    "{% if add_generation_prompt %}<|assistant|>{% endif %}"
)


def _tiny_model_dir(path: Path) -> str:
    """A byte-level tokenizer with a chat template and a 1-layer GPT-2 config, saved like a model repo."""
    from tiny_models import byte_tokenizer, tiny_gpt2_config

    tokenizer = byte_tokenizer(TEMPLATE)
    tokenizer.save_pretrained(path)
    tiny_gpt2_config(tokenizer, n_positions=4096, architectures=["GPT2LMHeadModel"]).save_pretrained(path)
    return str(path)


class ScriptedPolicy:
    """verl's `LLMServerClient.generate`, answered from a script: the responses of each task, in turn order.

    The task is told by its id in the prompt; `prompts` keeps each trajectory's decoded prompts.
    """

    def __init__(self, tokenizer: Any, scripts: dict[str, list[str]]) -> None:
        self.tokenizer = tokenizer
        self.scripts = scripts
        self.prompts: dict[str, list[str]] = {}

    async def generate(self, request_id: str, *, prompt_ids: list[int], sampling_params: dict, **kwargs: Any):
        from verl.workers.rollout.replica import TokenOutput

        prompt = self.tokenizer.decode(prompt_ids)
        (task,) = [t for t in self.scripts if f"task {t}" in prompt.split("<|assistant|>")[0]]
        turns = self.prompts.setdefault(f"{task}/{request_id}", [])
        turns.append(prompt)
        text = self.scripts[task][len(turns) - 1]
        return TokenOutput(token_ids=self.tokenizer.encode(text, add_special_tokens=False), stop_reason="completed")


def _config(tmp_path: Path, server_url: str, max_attempts: int, rows: list[dict]):
    """The example trainer config, composed by Hydra as `python -m verl.trainer.main_ppo` composes it."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    from hydra import compose, initialize_config_dir

    agent_loops = (EXAMPLE / "agent_loop.yaml").read_text()
    agent_loops = agent_loops.replace("http://127.0.0.1:8000", server_url).replace("expert: dqn", "expert: sim")
    agent_loops = agent_loops.replace("max_attempts: 2", f"max_attempts: {max_attempts}")
    (tmp_path / "agent_loop.yaml").write_text(agent_loops)
    data = tmp_path / "train.parquet"
    pq.write_table(pa.Table.from_pylist(rows), data)
    with initialize_config_dir(config_dir=str(EXAMPLE), version_base=None):
        return compose(
            config_name="vaora_multiturn",
            overrides=[
                f"actor_rollout_ref.model.path={_tiny_model_dir(tmp_path / 'model')}",
                f"actor_rollout_ref.rollout.agent.agent_loop_config_path={tmp_path / 'agent_loop.yaml'}",
                f"data.train_files={data}",
                f"data.val_files={data}",
                "actor_rollout_ref.rollout.response_length=4096",
                "actor_rollout_ref.rollout.prompt_length=256",
                "actor_rollout_ref.rollout.agent.num_workers=1",
            ],
        )


def _rows(tasks: list[str]) -> list[dict]:
    """verl rows as `vaora-client dataset --format verl` writes them, less the image (a text-only model)."""
    from vaora_client.datasets import Row, verl_rows

    rows = verl_rows([Row("phyre", "cross1-train", i, t, f"Solve task {t}.", b"") for i, t in enumerate(tasks)])
    for row in rows:
        del row["images"]
        row["prompt"][0]["content"] = row["prompt"][0]["content"].replace("<image>\n", "")
    return rows


def _rollout(config, scripts: dict[str, list[str]]):
    """verl's rollout of every dataset row: RLHFDataset, its collate_fn, AgentLoopWorker.generate_sequences."""
    from verl import DataProto
    from verl.experimental.agent_loop.agent_loop import AgentLoopWorker
    from verl.utils import hf_tokenizer
    from verl.utils.dataset.rl_dataset import RLHFDataset, collate_fn

    tokenizer = hf_tokenizer(config.actor_rollout_ref.model.path)
    dataset = RLHFDataset(config.data.train_files, tokenizer, config.data)
    batch = DataProto.from_single_dict(collate_fn([dataset[i] for i in range(len(dataset))]))
    policy = ScriptedPolicy(tokenizer, scripts)
    worker = AgentLoopWorker(config, llm_client=policy)
    output = asyncio.run(worker.generate_sequences(batch))
    return output, policy, tokenizer


def _feedback(url: str, attempts: list[str]) -> dict:
    body = {"env": "phyre", "task_id": TASK, "expert": "sim", "frames": False,
            "attempts": [{"completion": a} for a in attempts]}
    return httpx.post(url + "/feedback", json=body, timeout=120).raise_for_status().json()


def test_two_turn_episode_through_verls_agent_loop(server, tmp_path: Path) -> None:
    from vaora_client.verl_multiturn import AGENT_NAME

    other = "00002:050"
    config = _config(tmp_path, server.url, 2, _rows([TASK, other]))
    assert config.actor_rollout_ref.rollout.agent.default_agent_loop == AGENT_NAME  # the rows name no loop
    output, policy, tokenizer = _rollout(config, {TASK: [MISS, TRACE], other: [GARBAGE, ""]})
    first, both = _feedback(server.url, [MISS]), _feedback(server.url, [MISS, TRACE])

    attempts, feedback = output.non_tensor_batch["vaora_attempts"], output.non_tensor_batch["vaora_feedback"]
    assert list(attempts[0]) == [MISS, TRACE]  # both attempts, in order, in this trajectory's history
    assert feedback[0][0] == first["text"]  # turn 1's feedback is what /feedback says for that attempt
    assert first["status"] == "NOT_SOLVED" and "at [200, 200] with radius [5]" in first["text"]
    (turn1, turn2) = next(p for key, p in policy.prompts.items() if key.startswith(TASK))
    assert MISS in turn2 and first["text"] in turn2 and first["text"] not in turn1  # the policy saw it
    score = output.batch["rm_scores"][0].sum().item()
    assert score == pytest.approx(both["episode"]["score"])  # verl's reward is the episode reward
    assert both["episode"]["ended_at"] == 1 and score < _feedback(server.url, [TRACE])["episode"]["score"]
    assert output.non_tensor_batch["gated"][0] == pytest.approx(both["episode"]["gated"])  # GDPO's keys
    assert output.non_tensor_batch["grounding"][0] == pytest.approx(both["episode"]["grounding"])

    # The garbage episode ran both turns (its tool call was not run): each answer is an attempt with
    # zero score and a reason.
    assert list(attempts[1]) == [GARBAGE, ""]
    assert all("could not be used" in text for text in feedback[1])
    assert output.batch["rm_scores"][1].sum().item() == 0.0 and output.non_tensor_batch["error"][1] == ""

    # The feedback is context, not policy output: its tokens are masked out of the loss.
    mask = output.batch["response_mask"][0].tolist()
    generated = [tok for tok, m in zip(output.batch["responses"][0].tolist(), mask, strict=True) if m]
    assert tokenizer.decode(generated) == MISS + TRACE

    # verl's advantage step (0.9.1's legacy trainer, `trainer.use_v1=false`) reads GDPO's two rewards
    # from the episodes' reward_extra_info; one group of two: the solved episode above the garbage one.
    import numpy as np
    from omegaconf import OmegaConf
    from verl.trainer.ppo.ray_trainer import compute_advantage

    output.batch["token_level_rewards"] = output.batch["rm_scores"]
    output.non_tensor_batch["uid"] = np.array(["group", "group"], dtype=object)
    algorithm = OmegaConf.merge(config.algorithm, {})
    OmegaConf.set_struct(algorithm, False)  # gdpo_reward_keys is not in verl's schema: `+algorithm.` adds it
    algorithm.gdpo_reward_keys = ["gated", "grounding"]
    advantages = compute_advantage(output, "gdpo", config=algorithm).batch["advantages"]
    assert advantages[0][mask.index(1)] > 0 > advantages[1][0]


def test_one_attempt_scores_as_reward(server, tmp_path: Path) -> None:
    config = _config(tmp_path, server.url, 1, _rows([TASK]))
    output, policy, _ = _rollout(config, {TASK: [TRACE, MISS]})
    reward = httpx.post(server.url + "/reward", json={"env": "phyre", "task_id": TASK, "completion": TRACE,
                                                      "expert": "sim"}, timeout=120).json()
    assert [len(p) for p in policy.prompts.values()] == [1]  # K = 1: no second turn
    assert output.batch["rm_scores"][0].sum().item() == pytest.approx(reward["gated"] + reward["grounding"])
    assert list(output.non_tensor_batch["vaora_attempts"][0]) == [TRACE]


def test_readme_shows_the_example_files() -> None:
    """The README's multi-turn YAML blocks are these files, so the tested config is the documented one."""
    from test_client_integrations import _readme_blocks

    blocks = _readme_blocks("yaml")
    for name in ("agent_loop.yaml", "vaora_multiturn.yaml"):
        assert (EXAMPLE / name).read_text() in blocks
