"""The multi-turn episode of the trainer adapters (vaora_client._episode) against the real server.

No trainer needed: these are the history, stop and failure rules that `VaoraFeedbackAgentLoop` (verl)
applies each turn; tests/test_client_verl_multiturn.py runs them inside verl's own agent loop.
"""

from __future__ import annotations

import asyncio
import json
import logging
from pathlib import Path

import httpx
import pytest
from vaora_client import AsyncClient, HTTPStatusError, ServiceUnavailableError
from vaora_client._episode import EPISODE_KEYS, FeedbackSettings, FeedbackEpisode
from vaora_client._failures import ItemErrorLog
from vaora_client.verl import task_of

ROOT = Path(__file__).resolve().parents[1]
TRACE = (ROOT / "tests" / "data" / "paper_traces" / "phyre.txt").read_text()  # solves 00006:166, grounded
TASK = "00006:166"
LOG = logging.getLogger(__name__)
MISS = "<action>[200, 200, 5]</action>"  # placed, simulated, does not solve
WRONG = "<action>[10, 250, 3]</action>"  # another miss


class RecordingTransport(httpx.AsyncHTTPTransport):
    """The real transport, keeping each request body: what the episode sent."""

    def __init__(self) -> None:
        super().__init__()
        self.bodies: list[dict] = []

    async def handle_async_request(self, request: httpx.Request) -> httpx.Response:
        self.bodies.append(json.loads(request.content))
        return await super().handle_async_request(request)


def _run(url: str, texts: list[str], transport: httpx.AsyncBaseTransport | None = None, **settings):
    """Play `texts` as successive attempts until the episode is over; the episode and the turns."""

    async def main():
        async with AsyncClient(url, transport=transport) as client:
            episode = FeedbackEpisode(client, "phyre", settings.pop("task_id", TASK),
                                      FeedbackSettings(expert="sim", **settings), ItemErrorLog(LOG, "0.0"))
            turns = []
            for text in texts:
                if episode.done:
                    break
                turns.append(await episode.attempt(text))
            return episode, turns

    return asyncio.run(main())



def _feedback(url: str, attempts: list[str]) -> dict:
    body = {"env": "phyre", "task_id": TASK, "expert": "sim", "frames": False,
            "attempts": [{"completion": a} for a in attempts]}
    return httpx.post(url + "/feedback", json=body, timeout=120).raise_for_status().json()


def test_each_turn_sends_the_whole_history_and_relays_its_feedback(server) -> None:
    transport = RecordingTransport()
    episode, turns = _run(server.url, [MISS, WRONG, TRACE], transport, max_attempts=3)
    sent = [[a["completion"] for a in body["attempts"]] for body in transport.bodies]
    assert sent == [[MISS], [MISS, WRONG], [MISS, WRONG, TRACE]]  # the server keeps nothing: all, each time
    assert [t.text for t in turns] == [_feedback(server.url, attempts)["text"] for attempts in sent]
    assert [t.done for t in turns] == [False, False, True]
    assert episode.attempts == [MISS, WRONG, TRACE] and episode.feedback == [t.text for t in turns]
    expected = _feedback(server.url, [MISS, WRONG, TRACE])["episode"]
    assert episode.score == pytest.approx(expected["score"]) and expected["ended_at"] == 2
    summary = episode.summary()
    assert tuple(summary) == EPISODE_KEYS and summary["solved"] is True and summary["attempts"] == 3
    assert summary["gated"] == pytest.approx(expected["gated"]) and summary["error"] == ""
    assert turns[2].score == pytest.approx(_feedback(server.url, [TRACE])["reward"]["score"])


def test_a_solve_ends_the_episode_and_k_1_is_the_single_turn_reward(server) -> None:
    episode, turns = _run(server.url, [TRACE, MISS], max_attempts=3)
    assert len(turns) == 1 and episode.done and episode.summary()["solved"] is True
    reward = httpx.post(server.url + "/reward", json={"env": "phyre", "task_id": TASK, "completion": TRACE,
                                                      "expert": "sim"}, timeout=120).json()
    assert episode.score == pytest.approx(reward["gated"] + reward["grounding"])

    async def again() -> None:
        async with AsyncClient(server.url) as client:
            ep = FeedbackEpisode(client, "phyre", TASK, FeedbackSettings(max_attempts=1, expert="sim"),
                                 ItemErrorLog(LOG, "0.0"))
            await ep.attempt(MISS)
            await ep.attempt(MISS)

    with pytest.raises(RuntimeError, match="over"):
        asyncio.run(again())  # K = 1 reached: no second attempt is sent


@pytest.mark.parametrize("garbage", ["", "no idea", "<action>not numbers</action>", "\x00\ufffd" * 50])
def test_a_bad_response_is_an_attempt_with_zero_score_and_a_reason(server, garbage: str) -> None:
    episode, turns = _run(server.url, [garbage, TRACE], max_attempts=2)
    assert turns[0].score == 0.0 and not turns[0].done
    assert "could not be used" in turns[0].text  # the server's reason, shown to the policy
    assert episode.attempts == [garbage, TRACE] and episode.summary()["error"] == ""
    assert episode.score == pytest.approx(_feedback(server.url, [garbage, TRACE])["episode"]["score"])


def test_a_refused_episode_scores_zero_with_the_reason(server) -> None:
    log = ItemErrorLog(LOG, "0.0")

    async def main():
        async with AsyncClient(server.url) as client:
            episode = FeedbackEpisode(client, "phyre", "99999:999", FeedbackSettings(expert="sim"), log)
            return episode, await episode.attempt(MISS)

    episode, turn = asyncio.run(main())
    assert turn.done and turn.score == 0.0 and "99999:999" in turn.text
    assert episode.done and episode.score == 0.0 and episode.summary()["error"].startswith("HTTPStatusError[")
    assert log.counts == {"unknown_task": 1}


def test_a_wrong_setting_raises(server) -> None:
    with pytest.raises(HTTPStatusError, match="reward") as info:  # every episode would fail the same way
        _run(server.url, [MISS], reward="no-such-preset")
    assert info.value.field == "reward"


def test_an_outage_raises_or_scores_zero(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "0.3")
    dead = "http://127.0.0.1:9"  # the discard port: nothing answers
    with pytest.raises(ServiceUnavailableError, match="on_error: zero"):
        _run(dead, [MISS])
    episode, turns = _run(dead, [MISS, MISS], on_error="zero")
    assert len(turns) == 1 and turns[0].done and episode.score == 0.0
    assert episode.summary()["error"].startswith("ConnectError")


@pytest.mark.parametrize("bad", [{"max_attempts": 0}, {"max_attempts": 17}, {"max_attempts": True},
                                 {"max_attempts": 2.0}, {"on_error": "ignore"}])
def test_settings_are_checked(bad: dict) -> None:
    with pytest.raises(ValueError):
        FeedbackSettings(**bad)


def test_task_of_reads_the_row_as_the_single_turn_adapter() -> None:
    assert task_of("vaora/vtools", {"task_id": "Basic"}) == ("vtools", "Basic")
    assert task_of("vaora/phyre", {"task_id": TASK, "env": "phyre"}) == ("phyre", TASK)
    assert task_of("other", {}, ground_truth=TASK) == ("phyre", TASK)
    with pytest.raises(ValueError, match="no task id"):
        task_of("vaora/phyre", {"task_id": " "})
