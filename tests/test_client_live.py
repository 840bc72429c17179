"""vaora-client against the real service (`vaora serve` on loopback): the contract of API_ASSUMPTIONS.md.

Slow (starts the worker pool); skipped until `vaora serve` exists. `pytest -m slow tests/test_client_live.py`.
"""

from __future__ import annotations

import asyncio
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import vaora_client as vc
from vaora_client.trl import reward_funcs
from vaora_client.verl import RESULT_KEYS, compute_score

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 180  # the pool preloads tasks and the expert in every worker
COMPLETION = (
    "<scene_answer>[GREEN BALL] is at [CENTER] [128, 128] with size [20]</scene_answer>\n"
    "<causal_actions_answer></causal_actions_answer>\n<placement_answer></placement_answer>\n"
    "<action>[128, 40, 10]</action>"
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    port = _free_port()
    log = tmp_path_factory.mktemp("live") / "serve.log"
    env = {**os.environ, "VAORA_HOST": "127.0.0.1", "VAORA_PORT": str(port), "VAORA_WORKERS": "2"}
    server = subprocess.Popen(
        [sys.executable, "-m", "service", "serve"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=log.open("wb"),
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        with vc.Client(base, retry=vc.NO_RETRY, timeout=vc.Timeout(read=5)) as client:
            while True:
                try:
                    if client.readyz().ok:
                        break
                except vc.TransportError:
                    pass
                if server.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"service did not become ready: {log.read_text()[-2000:]}")
                time.sleep(0.5)
        yield base
    finally:
        server.terminate()
        server.wait(timeout=30)


def test_every_endpoint(url: str) -> None:
    with vc.Client(url) as client:
        ids = client.tasks("phyre")
        assert ids and client.tasks("phyre", split="cross1-test")
        task = ids[0]
        assert client.task("phyre", task).task_id == task
        assert client.image("phyre", task).startswith(b"\x89PNG")
        assert client.prompt("phyre", task).text
        assert client.simulate("phyre", task, [128, 40, 10], action_space="pixel").status in {"SOLVED", "NOT_SOLVED"}
        assert client.simulate("phyre", "00006:166", [51, 39, 23], action_space="pixel").solved  # the paper's trace
        assert client.simulate("phyre", "00006:166", [51, 39, 23], action_space="normalized").status == "INVALID"
        assert len(client.dqn("phyre", task, [[128, 40, 10], [30, 30, 5]], action_space="pixel").p_success) == 2
        splits = client.splits("phyre")
        assert {"cross1-train", "cross1-test"} <= set(splits)
        assert set(client.tasks("phyre", split="cross1-train")).isdisjoint(client.tasks("phyre", split="cross1-test"))
        assert client.limits().advertised and client.limits().max_body_bytes > 0  # the server publishes them
        r = client.reward("phyre", task, COMPLETION)
        assert 0 <= r.grounding <= 1 and r.reward_version
        results = client.reward_batch(
            [vc.RewardItem("phyre", task, COMPLETION), vc.RewardItem("phyre", "nope", "x")]
        )
        assert isinstance(results[0], vc.RewardBreakdown) and isinstance(results[1], vc.ItemError)
        assert results[1].index == 1 and results[1].code
        with pytest.raises(vc.NotFoundError):
            client.tasks("no-such-env")
        assert len(client.get_reward([COMPLETION], prompts=[""], labels=[task]).rewards) == 1


def test_adapters_with_one_bad_item_score_the_rest(url: str) -> None:
    async def verl() -> list[dict]:
        tasks = ["00006:166", "no-such-task", "00000:001"]
        return await asyncio.gather(*(compute_score("vaora/phyre", COMPLETION, t, {}, url=url) for t in tasks))

    good, bad, other = asyncio.run(verl())
    assert good["error"] == other["error"] == "" and bad["score"] == 0.0 and "unknown_task" in bad["error"]
    (score,) = reward_funcs(("score",), url=url)
    out = score(prompts=["p"] * 3, completions=[COMPLETION] * 3, task_id=["00006:166", "no-such-task", "00000:001"])
    assert isinstance(out[0], float) and out[1] is None and isinstance(out[2], float)


def test_adapters_raise_once_the_server_is_stopped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from conftest import start_server
    from vaora_client.verl import compute_score as verl_score

    server = start_server(tmp_path)
    try:
        assert asyncio.run(verl_score("vaora/phyre", COMPLETION, "00006:166", {}, url=server.url))["error"] == ""
    finally:
        server.stop()
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "2")
    with pytest.raises(vc.ServiceUnavailableError):
        asyncio.run(verl_score("vaora/phyre", COMPLETION, "00006:166", {}, url=server.url))
    (gated,) = reward_funcs(("gated",), url=server.url)
    with pytest.raises(vc.ServiceUnavailableError):
        gated(prompts=["p"], completions=[COMPLETION], task_id=["00006:166"])


def test_adapters(url: str) -> None:
    with vc.Client(url) as client:
        task = client.tasks("phyre")[0]

    async def verl() -> list[dict]:
        return await asyncio.gather(
            *(compute_score("vaora/phyre", COMPLETION, task, {"task_id": task}, url=url) for _ in range(8))
        )

    assert all(tuple(r) == RESULT_KEYS and r["error"] == "" for r in asyncio.run(verl()))
    gated, grounding = reward_funcs(("gated", "grounding"), url=url)
    out = gated(prompts=["p"] * 4, completions=[COMPLETION] * 4, task_id=[task] * 4)
    assert (
        all(isinstance(v, float) for v in out)
        and len(grounding(prompts=["p"] * 4, completions=[COMPLETION] * 4, task_id=[task] * 4)) == 4
    )
