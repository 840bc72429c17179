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
    probe = subprocess.run(
        [sys.executable, "-m", "service.cli", "serve", "--help"], cwd=ROOT, capture_output=True, text=True
    )
    if probe.returncode != 0:
        pytest.skip("`vaora serve` is not there yet")
    port = _free_port()
    log = tmp_path_factory.mktemp("live") / "serve.log"
    env = {**os.environ, "VAORA_HOST": "127.0.0.1", "VAORA_PORT": str(port), "VAORA_WORKERS": "2"}
    server = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "serve"],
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
        assert client.simulate("phyre", task, [128, 40, 10]).status in {"SOLVED", "NOT_SOLVED", "INVALID"}
        assert len(client.dqn("phyre", task, [[128, 40, 10], [30, 30, 5]]).p_success) == 2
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
