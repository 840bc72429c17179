"""The TRL multi-turn adapter: the episode's history and bad input against the real server, and TRL's own
GRPOTrainer tool-call loop playing two-turn episodes through it (where trl is installed)."""

from __future__ import annotations

import asyncio
import json
import pickle
from pathlib import Path

import pytest
import vaora_client.trl_multiturn as vmt
from vaora_client import Client, ServiceUnavailableError

ROOT = Path(__file__).resolve().parents[1]
TRACE = (ROOT / "tests" / "data" / "paper_traces" / "phyre.txt").read_text()
TASK = "00006:166"  # the paper trace's action solves it
MISS = TRACE.replace("[51, 39, 23]\n</action>", "[200, 200, 5]\n</action>")  # same reasoning, an action that misses
assert MISS != TRACE


def _episode(url: str, **settings: object) -> vmt.VaoraEpisode:
    return vmt.episode_factory(url=url, expert="sim", **settings)()


def _play(env: vmt.VaoraEpisode, answer: object) -> object:
    return asyncio.run(env.attempt(answer))


def _direct(url: str, attempts: list[str], task: str = TASK):
    with Client(url) as client:
        return client.feedback("phyre", task, [{"completion": a} for a in attempts], expert="sim", frames=False)


def test_episode_sends_its_whole_history_and_stops_at_the_first_solve(server) -> None:
    env = _episode(server.url)
    guide = env.reset(prompt=[{"role": "user", "content": "x"}], task_id=TASK, env="phyre", turns=3)
    assert guide is not None and "3 attempt(s)" in guide and env.turns == 3
    first, second = _play(env, MISS), _play(env, TRACE)
    assert first == _direct(server.url, [MISS]).text and "NOT SOLVED" in first
    expected = _direct(server.url, [MISS, TRACE])
    assert second == expected.text and expected.turn == 2  # the service answered the second of two attempts
    assert env.attempts == ({"completion": MISS}, {"completion": TRACE}) and env.over
    assert _play(env, MISS) == "The episode is over; this attempt is not scored."
    assert len(env.attempts) == 2
    assert dict(env.episode) == dict(expected.episode) and env.episode["ended_at"] == 1
    gated, grounding = vmt.episode_reward_funcs(("gated", "grounding"))
    assert gated([""], [[]], environments=[env]) == [pytest.approx(expected.episode["gated"])]
    assert grounding([""], [[]], environments=[env]) == [pytest.approx(expected.episode["grounding"])]
    # A pooled instance starts afresh.
    env.reset(task_id=TASK)
    assert env.attempts == () and env.turns == vmt.DEFAULT_TURNS and not env.over and env.episode is None


def test_k_attempts_end_the_episode_and_k1_is_the_single_turn_reward(server) -> None:
    env = _episode(server.url, guide=False)
    assert env.reset(task_id=TASK, turns=1) is None
    _play(env, MISS)
    assert env.over and _play(env, TRACE).startswith("The episode is over")
    with Client(server.url) as client:
        single = client.reward("phyre", TASK, MISS, expert="sim")
    (score,) = vmt.VaoraEpisodeReward("score")([""], [[]], environments=[env])
    assert env.episode["gated"] == pytest.approx(single.gated)
    assert env.episode["grounding"] == pytest.approx(single.grounding)
    assert score == pytest.approx(single.gated + single.grounding)


def test_a_policy_that_never_calls_the_tool_made_one_attempt(server) -> None:
    env = _episode(server.url)
    env.reset(task_id=TASK, turns=2)
    completion = [{"role": "assistant", "content": TRACE}]  # answered in plain text, no tool call
    (score,) = vmt.VaoraEpisodeReward("score")([""], [completion], environments=[env])
    assert env.attempts == ({"completion": TRACE},) and score == pytest.approx(_direct(server.url, [TRACE]).episode["score"])


def test_frames_come_back_as_trls_multimodal_tool_answer(server) -> None:
    pytest.importorskip("PIL")
    env = _episode(server.url, frames=True)
    env.reset(task_id=TASK, turns=2)
    blocks = _play(env, MISS)
    images, text = blocks[:-1], blocks[-1]
    assert text == {"type": "text", "text": _direct(server.url, [MISS]).text}
    names = [frame["name"] for frame in env.feedbacks[0].frames]
    assert len(images) == len(names) and "final" in names  # one image per key frame, in order
    assert all(b["type"] == "image" and b["image"].size == (256, 256) for b in images)


@pytest.mark.parametrize(
    "answer,why",
    [
        ("", "an empty answer"),
        ("no action at all", "no <action>"),
        ("<action>[1, 2, 3]</action>", "a ball that does not fit"),
        (12345, "a number instead of text"),
        ({"x": 1}, "an object instead of text"),
    ],
)
def test_bad_answers_are_attempts_scored_zero_with_a_reason(server, answer: object, why: str) -> None:
    env = _episode(server.url)
    env.reset(task_id=TASK, turns=2)
    text = _play(env, answer)
    assert isinstance(text, str) and ("could not be used" in text or "INVALID" in text), why
    assert env.attempts == ({"completion": str(answer)},) and env.episode["score"] == 0.0, why


def test_refused_episodes_are_left_out_and_wrong_settings_raise(server) -> None:
    vmt.ITEM_ERRORS.reset()
    env = _episode(server.url)
    env.reset(task_id="no-such-task")
    assert _play(env, TRACE).startswith("The reward service refused this attempt: unknown PHYRE task_id")
    assert env.over and vmt.VaoraEpisodeReward("gated")([""], [[]], environments=[env]) == [None]
    long = _episode(server.url)
    long.reset(task_id=TASK)
    _play(long, "x" * 1_000_001)  # over the server's VAORA_MAX_COMPLETION_CHARS
    assert vmt.VaoraEpisodeReward("gated")([""], [[]], environments=[long]) == [None]
    assert vmt.ITEM_ERRORS.counts == {"unknown_task": 1, "completion_too_long": 1}
    wrong = _episode(server.url, expert_split="cross9")  # a setting every episode shares: loud
    wrong.reset(task_id=TASK)
    _play(wrong, TRACE)
    with pytest.raises(Exception, match="expert_split"):
        vmt.VaoraEpisodeReward("gated")([""], [[]], environments=[wrong])


def _dead_url() -> str:
    from client_fakes import StubService

    with StubService() as stub:
        return stub.url


def test_outage_raises_from_the_reward_or_leaves_the_episode_out(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "0.5")
    url = _dead_url()
    env = vmt.episode_factory(url=url, timeout_s=1.0)()
    env.reset(task_id=TASK)
    assert _play(env, TRACE) == "The reward service did not answer; this attempt was not scored."
    with pytest.raises(ServiceUnavailableError, match="on_error=None"):
        vmt.VaoraEpisodeReward("gated")([""], [[]], environments=[env])
    masked = vmt.episode_factory(url=url, timeout_s=1.0, on_error=None)()
    masked.reset(task_id=TASK)
    _play(masked, TRACE)
    assert vmt.VaoraEpisodeReward("gated")([""], [[]], environments=[masked]) == [None]


def test_rows_and_settings_are_checked() -> None:
    env = vmt.episode_factory()()
    with pytest.raises(ValueError, match="task id"):
        env.reset(prompt="x")
    for turns in (0, 17, "two", 1.5, True):
        with pytest.raises(ValueError, match="turns"):
            env.reset(task_id=TASK, turns=turns)
    with pytest.raises(ValueError, match="turns"):
        vmt.episode_factory(turns=0)
    with pytest.raises(ValueError, match="unknown component"):
        vmt.VaoraEpisodeReward("p_success")
    with pytest.raises(ValueError, match="environment_factory"):
        vmt.VaoraEpisodeReward("gated")([""], [""])


def test_factory_and_rewards_pickle_and_expose_one_tool() -> None:
    import inspect

    factory = pickle.loads(pickle.dumps(vmt.episode_factory(url="http://h:1", turns=4)))
    env = factory()
    assert env.settings.turns == 4 and env.settings.service.url == "http://h:1"
    public = [n for n, _ in inspect.getmembers(type(env), inspect.isfunction) if not n.startswith("_")]
    assert public == ["attempt", "reset"]  # TRL makes every public method but reset a tool
    funcs = [pickle.loads(pickle.dumps(f)) for f in vmt.episode_reward_funcs()]
    assert [f.__name__ for f in funcs] == ["vaora_episode_gated", "vaora_episode_grounding"]


# -- TRL's own GRPOTrainer (runs where trl is installed; `make test-integrations`) ---------------------------


def _tool_call(answer: str) -> str:
    return "<tool_call>\n" + json.dumps({"name": "attempt", "arguments": {"answer": answer}}) + "\n</tool_call>"


# A tool-calling chat template in the Qwen format TRL parses (its `qwen3_schema`). The model below sees
# only its last token, so the generation header after a tool answer is a token of its own.
CHAT_TEMPLATE = (
    "{% for m in messages %}"
    "{% if m['role'] == 'assistant' %}<|assistant|>{{ m['content'] }}"
    "{% for c in m.get('tool_calls') or [] %}<tool_call>\n"
    "{{ {'name': c['function']['name'], 'arguments': c['function']['arguments']} | tojson }}\n</tool_call>"
    "{% endfor %}<|im_end|>"
    "{% elif m['role'] == 'tool' %}<|tool|>{{ m['content'] }}<|im_end|>"
    "{% elif m['content'] is string %}<|user|>{{ m['content'] }}<|im_end|>"
    "{% else %}<|user|>{% for p in m['content'] if p['type'] == 'text' %}{{ p['text'] }}{% endfor %}<|im_end|>"
    "{% endif %}"
    "{% endfor %}"
    "{% if add_generation_prompt %}"
    "{% if messages[-1]['role'] == 'tool' %}<|retry|>{% else %}<|assistant|>{% endif %}{% endif %}"
)


def _scripted_policy():
    """A real GPT-2 whose next token depends only on the current one (a bigram table in its weights).

    First turn: it calls `attempt` with MISS. After feedback: MISS or TRACE, each with probability 1/2,
    so groups differ in reward and the GRPO step has a gradient. Each call is one added token.
    """
    import torch
    from tokenizers import AddedToken, Tokenizer, decoders, models, pre_tokenizers
    from transformers import GPT2Config, GPT2LMHeadModel, PreTrainedTokenizerFast
    from trl.chat_template_utils import qwen3_schema

    alphabet = sorted(pre_tokenizers.ByteLevel.alphabet())
    tok = Tokenizer(models.BPE(vocab={ch: i for i, ch in enumerate(alphabet)}, merges=[]))
    tok.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tok.decoder = decoders.ByteLevel()
    tok.add_special_tokens(["<|user|>", "<|assistant|>", "<|retry|>", "<|tool|>", "<|im_end|>", "<|unused|>"])
    miss, hit = _tool_call(MISS), _tool_call(TRACE)
    tok.add_tokens([AddedToken(t, normalized=False, special=False) for t in (miss, hit)])
    tokenizer = PreTrainedTokenizerFast(tokenizer_object=tok, eos_token="<|im_end|>", pad_token="<|im_end|>")
    tokenizer.chat_template = CHAT_TEMPLATE
    tokenizer.response_schema = qwen3_schema
    size = len(tokenizer)
    ids = tokenizer.convert_tokens_to_ids
    config = GPT2Config(vocab_size=size, n_positions=8192, n_embd=size, n_layer=1, n_head=1,
                        eos_token_id=ids("<|im_end|>"), pad_token_id=ids("<|im_end|>"), bos_token_id=None,
                        tie_word_embeddings=False, embd_pdrop=0.0, attn_pdrop=0.0, resid_pdrop=0.0)
    model = GPT2LMHeadModel(config)
    nexts = torch.zeros(size, size)  # [next, current]: which tokens may follow each token
    nexts[ids("<|im_end|>"), :] = 1.0  # by default: end the turn
    nexts[:, ids("<|assistant|>")] = 0.0
    nexts[ids(miss), ids("<|assistant|>")] = 1.0
    nexts[:, ids("<|retry|>")] = 0.0
    nexts[ids(miss), ids("<|retry|>")] = nexts[ids(hit), ids("<|retry|>")] = 1.0
    # ln_f centres the one-hot state, which would add -row_sum/sqrt(size) to every logit of a row; a column
    # no token ever reaches (`<|unused|>`) makes each row sum to 0, so logits are exactly 20 * nexts[:, current].
    nexts[:, ids("<|unused|>")] = 0.0
    nexts[:, ids("<|unused|>")] = -nexts.sum(dim=1)
    with torch.no_grad():
        for p in model.parameters():
            p.zero_()  # attention and MLP add nothing; position embeddings are zero
        model.transformer.wte.weight.copy_(torch.eye(size))
        for norm in (model.transformer.h[0].ln_1, model.transformer.h[0].ln_2, model.transformer.ln_f):
            norm.weight.fill_(1.0)
        model.lm_head.weight.copy_(20.0 / size**0.5 * nexts)
    return model, tokenizer


def _check_rollout(url: str, env: vmt.VaoraEpisode, completion: list, reward: tuple, calls: int) -> list[str]:
    """One rollout as TRL recorded it against what the service says of its attempts; the attempts' texts."""
    texts = [a["completion"] for a in env.attempts]
    assert 1 <= len(texts) <= env.turns and texts[0] == MISS  # the scripted policy always tries MISS first
    fed_back = [m["content"] for m in completion if m["role"] == "tool"]
    for j in range(len(texts)):
        assert fed_back[j] == _direct(url, texts[: j + 1], env.task[1]).text
    # TRL ran `calls` tool calls (max_tool_calling_iterations); those after the episode's end were not scored.
    assert fed_back[len(texts):] == ["The episode is over; this attempt is not scored."] * (calls - len(texts))
    episode = _direct(url, texts, env.task[1]).episode
    assert reward == (pytest.approx(episode["gated"]), pytest.approx(episode["grounding"]))
    return texts


def test_trl_grpo_trainer_plays_two_turn_episodes(server, tmp_path: Path) -> None:
    pytest.importorskip("trl")
    from datasets import Dataset
    from trl import GRPOConfig, GRPOTrainer

    model, tokenizer = _scripted_policy()
    prompt = [{"role": "user", "content": "Place the red ball so the green ball ends in the blue jar."}]
    dataset = Dataset.from_dict(
        {"prompt": [prompt, prompt], "task_id": [TASK, TASK], "env": ["phyre", "phyre"], "turns": [2, 1]}
    )
    args = GRPOConfig(
        output_dir=str(tmp_path / "out"), per_device_train_batch_size=16, num_generations=8,
        max_completion_length=3000, max_tool_calling_iterations=2, max_steps=1, report_to=[], use_cpu=True,
        logging_steps=1, save_strategy="no", seed=0,
    )
    trainer = GRPOTrainer(
        model=model, args=args, train_dataset=dataset, processing_class=tokenizer,
        reward_funcs=vmt.episode_reward_funcs(("gated", "grounding")),
        environment_factory=vmt.episode_factory(url=server.url, expert="sim", guide=False),
    )
    trainer.train()

    # TRL's own record of the step: the rollouts in order (a group's 8 together), what it fed back to the
    # policy, the rewards it took and the advantages it computed from them.
    environments = trainer.environments
    completions = list(trainer._logs["completion"])
    gated = list(trainer._logs["rewards"]["vaora_episode_gated"])
    grounding = list(trainer._logs["rewards"]["vaora_episode_grounding"])
    advantages = list(trainer._logs["advantages"])
    assert len(environments) == len(completions) == len(advantages) == 16
    with Client(server.url) as client:
        single = client.reward("phyre", TASK, MISS, expert="sim")
    second_attempts = []
    for env, completion, g, r, advantage in zip(environments, completions, gated, grounding, advantages, strict=True):
        texts = _check_rollout(server.url, env, completion, (g, r), calls=2)
        assert len(texts) == env.turns  # MISS never solves this task: every turn was used
        if env.turns == 1:
            assert (g, r) == (pytest.approx(single.gated), pytest.approx(single.grounding))
            assert abs(advantage) < 1e-2  # the same attempt in the whole group (float32 rounding / 1e-4)
        else:
            second_attempts.append(texts[1])
            assert (advantage > 0) == (texts[1] == TRACE)  # solving on the second try beats missing twice
    # Sampled 1/2 each after feedback: both happened in the group (probability 1 - 2/2**8; seeded), so
    # the step had a gradient.
    assert set(second_attempts) == {MISS, TRACE}
    logged = trainer.state.log_history[0]
    assert logged["rewards/vaora_episode_gated/mean"] == pytest.approx(sum(gated) / 16)
    assert logged["vaora/attempts_mean"] == pytest.approx(1.5) and logged["grad_norm"] > 0


def test_the_example_script_trains_on_a_vaora_client_dataset(server, tmp_path: Path) -> None:
    pytest.importorskip("trl")
    import importlib.util
    import subprocess
    import sys

    from datasets import load_from_disk

    cli = Path(sys.executable).parent / "vaora-client"
    subprocess.run([str(cli), "dataset", "--url", server.url, "--env", "phyre", "--split", "cross1-test",
                    "--out", str(tmp_path / "data"), "--format", "trl", "--limit", "2"], check=True)
    dataset = load_from_disk(str(tmp_path / "data" / "trl" / "cross1-test")).remove_columns("image")
    dataset = dataset.map(  # the appendix prompt's text parts only: a text model
        lambda row: {"prompt": [{"role": m["role"], "content": [{"type": "text", "text": p["text"]}
                                                                  for p in m["content"] if p["type"] == "text"]}
                                for m in row["prompt"]]}
    )
    spec = importlib.util.spec_from_file_location("train", ROOT / "clients" / "examples" / "trl_multiturn" / "train.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    model, tokenizer = _scripted_policy()
    trainer = example.build_trainer(
        model, dataset, url=server.url, turns=2, processing_class=tokenizer, output_dir=str(tmp_path / "out"),
        use_cpu=True, bf16=False, max_steps=1, num_generations=2, per_device_train_batch_size=4,
        max_completion_length=3000, report_to=[],
        save_strategy="no", logging_steps=1,
    )
    trainer.train()
    rewards = zip(trainer._logs["rewards"]["vaora_episode_gated"], trainer._logs["rewards"]["vaora_episode_grounding"])
    for env, completion, reward in zip(trainer.environments, trainer._logs["completion"], rewards, strict=True):
        assert env.task[1] in set(dataset["task_id"]) and env.turns == 2
        _check_rollout(server.url, env, completion, reward, calls=2)
