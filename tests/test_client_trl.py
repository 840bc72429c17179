"""The TRL adapter: reward_funcs contract, pickling, one HTTP call per step, a real GRPOTrainer step."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest
import vaora_client.trl as vtrl
from client_fakes import StubService, stub_breakdown
from vaora_client import ServiceUnavailableError
from vaora_client.models import COMPONENTS

PROMPTS = ["p0", "p1", "p2", "p3"]
COMPLETIONS = [
    "SOLVED <action>",
    "nothing",
    [{"role": "assistant", "content": "SOLVED chat"}],
    [{"role": "assistant", "content": [{"type": "text", "text": "multi"}, {"type": "image"}]}],
]
TEXTS = ["SOLVED <action>", "nothing", "SOLVED chat", "multi"]
TASKS = ["00000:001", "00000:002", "missing", "00000:003"]


def test_module_level_callables_have_fixed_names_and_pickle() -> None:
    for component in COMPONENTS:
        fn = getattr(vtrl, f"vaora_{component}")
        clone = pickle.loads(pickle.dumps(fn))
        assert clone.__name__ == fn.__name__ == f"vaora_{component}" and clone.settings == fn.settings
    with pytest.raises(ValueError, match="unknown component"):
        vtrl.ServiceReward("nope")


def test_components_share_one_batched_request_per_step() -> None:
    with StubService() as server:
        funcs = vtrl.reward_funcs(("gated", "grounding", "success"), url=server.url)
        funcs = [pickle.loads(pickle.dumps(f)) for f in funcs]  # as a worker process would get them
        metrics: dict[str, float] = {}
        outs = [
            f(
                prompts=PROMPTS,
                completions=COMPLETIONS,
                completion_ids=[[1]] * 4,
                task_id=TASKS,
                env=["phyre"] * 4,
                trainer_state=None,
                log_metric=metrics.__setitem__,
            )
            for f in funcs
        ]
        assert len(server.attempts("/reward")) == 1
        funcs[0](
            prompts=PROMPTS, completions=COMPLETIONS[::-1], task_id=TASKS[::-1]
        )  # a new step: a new call
        assert len(server.attempts("/reward")) == 2
        sent = [item["completion"] for item in server.attempts("/reward")[0].body["items"]]
    gated, grounding, success = outs
    assert sent == TEXTS
    assert gated[2] is None and grounding[2] is None  # the service failed for that sample: excluded, not 0
    assert gated[0] == pytest.approx(stub_breakdown(TASKS[0], TEXTS[0])["gated"])
    assert grounding[1] == pytest.approx(stub_breakdown(TASKS[1], TEXTS[1])["grounding"])
    assert success == [1.0, 0.0, None, 0.0]
    assert metrics == {"vaora/failed_fraction": 0.25}


def _dead_url() -> str:
    with StubService() as server:
        return server.url


def test_service_down_raises_the_typed_outage_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "1")
    fn = vtrl.ServiceReward("gated", vtrl.ServiceSettings(url=_dead_url(), timeout_s=1.0))
    with pytest.raises(ServiceUnavailableError, match="on_error=None") as info:
        fn(prompts=PROMPTS, completions=TEXTS, task_id=TASKS)
    assert info.value.items == 4 and info.value.context.attempts > 1


def test_service_down_with_on_error_none_masks_the_step(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "0.5")
    fn = vtrl.ServiceReward("gated", vtrl.ServiceSettings(url=_dead_url(), timeout_s=1.0, on_error=None))
    assert fn(prompts=PROMPTS, completions=TEXTS, task_id=TASKS) == [None] * 4


def test_item_errors_are_counted_and_warned_once(caplog: pytest.LogCaptureFixture) -> None:
    vtrl.ITEM_ERRORS.reset()
    with StubService() as server, caplog.at_level("WARNING", logger="vaora_client.trl"):
        fn = vtrl.ServiceReward("score", vtrl.ServiceSettings(url=server.url, reward="eg"))
        out = fn(prompts=PROMPTS * 2, completions=TEXTS * 2, task_id=TASKS * 2)
        sent = server.attempts("/reward")[0].body["items"]
    assert [v is None for v in out] == [False, False, True, False] * 2
    assert vtrl.ITEM_ERRORS.counts == {"unknown_task": 2}
    assert sum("unknown_task" in r.getMessage() for r in caplog.records) == 1
    assert {item["reward"] for item in sent} == {"eg"}


def test_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="on_error"):
        vtrl.ServiceSettings(on_error="zero")
    with pytest.raises(ValueError, match="no 'task_id'"):
        vtrl.vaora_gated(prompts=PROMPTS, completions=TEXTS, task_id=[None, "a", "b", "c"])


def test_missing_task_column_is_loud() -> None:
    with pytest.raises(ValueError, match="task_id"):
        vtrl.vaora_gated(prompts=PROMPTS, completions=TEXTS)


# -- TRL's own GRPOTrainer (runs where trl is installed; not a dependency of the default suite) -----------


def test_real_grpo_trainer_step(tmp_path: Path) -> None:
    pytest.importorskip("trl")
    from datasets import Dataset
    from tiny_models import byte_tokenizer, tiny_gpt2_config
    from transformers import GPT2LMHeadModel
    from trl import GRPOConfig, GRPOTrainer

    tokenizer = byte_tokenizer()
    model = GPT2LMHeadModel(tiny_gpt2_config(tokenizer))
    dataset = Dataset.from_dict(
        {"prompt": ["solve: ", "push: "] * 2, "task_id": ["00000:001", "00000:002"] * 2, "env": ["phyre"] * 4}
    )
    with StubService() as server:
        args = GRPOConfig(
            output_dir=str(tmp_path / "out"),
            per_device_train_batch_size=4,
            num_generations=4,
            max_completion_length=6,
            max_steps=1,
            report_to=[],
            use_cpu=True,
            logging_steps=1,
            save_strategy="no",
            multi_objective_aggregation="normalize_then_sum",
            reward_weights=[1.0, 1.0],
        )
        trainer = GRPOTrainer(
            model=model,
            reward_funcs=vtrl.reward_funcs(("gated", "grounding"), url=server.url),
            args=args,
            train_dataset=dataset,
            processing_class=tokenizer,
        )
        trainer.train()
        calls = server.attempts("/reward")
    assert len(calls) == 1 and len(calls[0].body["items"]) == 4  # one batched call for both components
    assert {item["task_id"] for item in calls[0].body["items"]} <= {"00000:001", "00000:002"}
    logged = trainer.state.log_history[0]
    assert "rewards/vaora_gated/mean" in logged and "rewards/vaora_grounding/mean" in logged
