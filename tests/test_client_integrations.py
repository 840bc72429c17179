"""verl's and TRL's own code driving vaora-client against the real server (`make test-integrations`).

Runs where verl and trl are installed (the `.venv-integrations` of the Makefile); skipped elsewhere.
"""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

pytest.importorskip("verl", reason="verl runs in `make test-integrations` (.venv-integrations)")
pytest.importorskip("trl", reason="trl runs in `make test-integrations` (.venv-integrations)")

ROOT = Path(__file__).resolve().parents[1]
TRACE = (ROOT / "tests" / "data" / "paper_traces" / "phyre.txt").read_text()
TASKS = ["00006:166", "00002:050", "no-such-task"]  # 00006:166: the paper trace's action solves it
TEXTS = [TRACE, "no reasoning at all <action>[120, 40, 10]</action>", TRACE]


def _server_scores(url: str) -> list[dict]:
    items = [{"env": "phyre", "task_id": t, "completion": c, "expert": "sim"} for t, c in zip(TASKS, TEXTS, strict=True)]
    return httpx.post(url + "/reward", json={"items": items}, timeout=120).json()["results"]


@pytest.mark.parametrize("manager", ["naive", "gdpo"])
def test_verl_reward_loop_against_the_real_server(server, tmp_path: Path, manager: str) -> None:
    import verl
    from omegaconf import OmegaConf
    from test_client_verl import _reward_loop_batch, _tiny_tokenizer_dir
    from verl.experimental.reward_loop.reward_loop import RewardLoopWorker

    config = OmegaConf.load(Path(verl.__file__).parent / "trainer/config/_generated_ppo_trainer.yaml")
    tokenizer_dir = _tiny_tokenizer_dir(tmp_path / "tok")
    OmegaConf.update(config, "actor_rollout_ref.model.path", tokenizer_dir)
    OmegaConf.update(config, "reward.reward_manager.name", manager)
    OmegaConf.update(
        config, "reward.custom_reward_function",
        {"path": "pkg://vaora_client.verl", "name": "compute_score",
         "reward_kwargs": {"url": server.url, "expert": "sim"}},
        force_add=True,
    )
    worker = RewardLoopWorker(config)
    data = _reward_loop_batch(tokenizer_dir, TEXTS, TASKS)
    outputs = worker.loop.run_until_complete(worker.compute_score_batch(data))
    expected = _server_scores(server.url)
    for out, want in zip(outputs[:2], expected[:2], strict=True):
        assert out["reward_score"] == pytest.approx(want["score"])
        assert out["reward_extra_info"]["grounding"] == pytest.approx(want["grounding"])
    assert outputs[0]["reward_score"] > 2.0  # grounded, and its action solves the task (expert "sim": p = 1)
    assert "error" in expected[2] and outputs[2]["reward_extra_info"]["error"]  # unknown task: an error, same keys
    assert {tuple(o["reward_extra_info"]) for o in outputs} == {tuple(outputs[0]["reward_extra_info"])}


def test_trl_grpo_step_against_the_real_server(server, tmp_path: Path) -> None:
    import vaora_client.trl as vtrl
    from datasets import Dataset
    from tiny_models import byte_tokenizer, tiny_gpt2_config
    from transformers import GPT2LMHeadModel
    from trl import GRPOConfig, GRPOTrainer

    tokenizer = byte_tokenizer()
    model = GPT2LMHeadModel(tiny_gpt2_config(tokenizer))
    dataset = Dataset.from_dict({"prompt": ["solve: ", "push: "] * 2, "task_id": TASKS[:2] * 2, "env": ["phyre"] * 4})
    args = GRPOConfig(
        output_dir=str(tmp_path / "out"), per_device_train_batch_size=4, num_generations=4,
        max_completion_length=6, max_steps=1, report_to=[], use_cpu=True, logging_steps=1,
        save_strategy="no", multi_objective_aggregation="normalize_then_sum", reward_weights=[1.0, 1.0],
    )
    trainer = GRPOTrainer(
        model=model, reward_funcs=vtrl.reward_funcs(("gated", "grounding"), url=server.url, expert="sim"),
        args=args, train_dataset=dataset, processing_class=tokenizer,
    )
    trainer.train()
    logged = trainer.state.log_history[0]
    # Random tokens from an untrained model: no sections, no action, so the real service scores both
    # components exactly 0 (a failed call would give None, which TRL logs as NaN).
    assert logged["rewards/vaora_gated/mean"] == 0.0 and logged["rewards/vaora_grounding/mean"] == 0.0


# -- the README's trainer configs, loaded by verl's and TRL's own code -------------------------------------


def _readme_blocks(language: str) -> list[str]:
    from sybil import Sybil
    from sybil.parsers.markdown import CodeBlockParser

    document = Sybil(parsers=[CodeBlockParser(language, lambda example: None)]).parse(ROOT / "clients" / "README.md")
    return [example.parsed for example in document.examples()]


def test_readme_verl_yaml_drives_verls_reward_loop(server, tmp_path: Path) -> None:
    import verl
    from omegaconf import OmegaConf, open_dict
    from test_client_verl import _reward_loop_batch, _tiny_tokenizer_dir
    from verl.experimental.reward_loop.reward_loop import RewardLoopWorker
    from verl.trainer.config import AlgoConfig
    from verl.utils.config import omega_conf_to_dataclass

    plain, gdpo = (OmegaConf.create(text.replace("127.0.0.1:8000", server.url.removeprefix("http://")))
                   for text in _readme_blocks("yaml")[:2])  # the single-turn blocks; multi-turn ones follow
    base = OmegaConf.load(Path(verl.__file__).parent / "trainer/config/_generated_ppo_trainer.yaml")
    tokenizer_dir = _tiny_tokenizer_dir(tmp_path / "tok")
    OmegaConf.update(base, "actor_rollout_ref.model.path", tokenizer_dir)
    for overrides, manager in ((plain, "naive"), (gdpo, "gdpo")):
        config = base.copy()
        with open_dict(config):  # reward_kwargs is not in verl's schema (the README says how to add it)
            config = OmegaConf.merge(config, overrides)
            OmegaConf.update(config, "reward.custom_reward_function.reward_kwargs.url", server.url, force_add=True)
            OmegaConf.update(config, "reward.custom_reward_function.reward_kwargs.expert", "sim", force_add=True)
        assert config.reward.reward_manager.name == manager
        algo = omega_conf_to_dataclass(config.algorithm, AlgoConfig)  # verl's own validation
        assert algo.adv_estimator == ("gdpo" if manager == "gdpo" else base.algorithm.adv_estimator)
        worker = RewardLoopWorker(config)
        data = _reward_loop_batch(tokenizer_dir, TEXTS[:2], TASKS[:2])
        outputs = worker.loop.run_until_complete(worker.compute_score_batch(data))
        assert [o["reward_score"] for o in outputs] == pytest.approx([r["score"] for r in _server_scores(server.url)[:2]])
    assert plain.data.train_files.endswith("cross1-train.parquet") and plain.data.val_files.endswith("cross1-test.parquet")
    # verl 0.9.1's V1 trainer computes advantages from rm_scores only; GDPO's keys need the legacy one
    assert gdpo.trainer.use_v1 is False


def test_readme_trl_block_builds_grpo_trainers(server, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import subprocess
    import sys

    from tiny_models import byte_tokenizer, tiny_gpt2_config
    from transformers import GPT2LMHeadModel

    cli = Path(sys.executable).parent / "vaora-client"
    subprocess.run(
        [str(cli), "dataset", "--url", server.url, "--env", "phyre", "--split", "cross1", "--out",
         str(tmp_path / "data"), "--limit", "2"],
        check=True,
    )
    model_dir = tmp_path / "tiny-model"
    tokenizer = byte_tokenizer(  # the dataset's prompts are conversational: text parts only, for a text model
        "{% for m in messages %}{% if m['content'] is string %}{{ m['content'] }}{% else %}"
        "{% for p in m['content'] %}{% if p['type'] == 'text' %}{{ p['text'] }}{% endif %}{% endfor %}"
        "{% endif %}{% endfor %}"
    )
    tokenizer.save_pretrained(model_dir)
    GPT2LMHeadModel(tiny_gpt2_config(tokenizer)).save_pretrained(model_dir)
    (block,) = [b for b in _readme_blocks("python") if "GRPOTrainer(" in b]
    monkeypatch.chdir(tmp_path)
    namespace = {"model": str(model_dir)}
    # As the block runs on a GPU trainer, but on this CPU: TRL's own check refuses bf16 without a GPU.
    block = block.replace("GRPOConfig(", "GRPOConfig(use_cpu=True, bf16=False, ")
    exec(block.replace("http://127.0.0.1:8000", server.url), namespace)
    from trl import GRPOConfig, GRPOTrainer

    assert isinstance(namespace["args"], GRPOConfig) and isinstance(namespace["trainer"], GRPOTrainer)
    assert [f.__name__ for f in namespace["trainer"].reward_funcs] == ["vaora_score"]
