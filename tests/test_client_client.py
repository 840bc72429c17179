"""Client and AsyncClient against loopback servers that fail on purpose, and MockTransport at the edge."""

from __future__ import annotations

import asyncio

import httpx
import pytest
import vaora_client as vc
from client_fakes import ScriptedServer, Step, StubService, stub_breakdown

OK = Step(200, stub_breakdown("t", "SOLVED <action>"))
FAST = vc.RetryPolicy(max_attempts=4, backoff_initial=0.01, backoff_max=0.05, total=10.0)


def reward(client: vc.Client) -> vc.RewardBreakdown:
    return client.reward("phyre", "00000:000", "SOLVED <action>")


def test_429_honours_retry_after_then_succeeds() -> None:
    with ScriptedServer({"/reward": [Step(429, {"detail": "busy"}, {"Retry-After": "0.3"}), OK]}) as server:
        with vc.Client(server.url, retry=FAST) as client:
            result = reward(client)
    seen = server.attempts("/reward")
    assert len(seen) == 2 and result.success
    assert seen[1].at - seen[0].at >= 0.3  # waited at least Retry-After
    assert seen[0].headers["X-Request-ID"] == seen[1].headers["X-Request-ID"]  # same id on every attempt


def test_503_and_dropped_connection_are_retried() -> None:
    script = {
        "/reward": [Step(503, {"error": {"code": "busy", "message": "pool full"}}), Step(drop=True), OK]
    }
    with ScriptedServer(script) as server, vc.Client(server.url, retry=FAST) as client:
        assert reward(client).score == pytest.approx(OK.body["score"])
    assert len(server.attempts("/reward")) == 3


@pytest.mark.parametrize(
    "status,error",
    [
        (400, vc.BadRequestError),
        (404, vc.NotFoundError),
        (413, vc.PayloadTooLargeError),
        (422, vc.BadRequestError),
        (409, vc.HTTPStatusError),
    ],
)
def test_other_4xx_never_retried(status: int, error: type[vc.HTTPStatusError]) -> None:
    body = {"error": {"code": "limit", "message": "completion over 16384 chars", "field": "completion"}}
    with (
        ScriptedServer({"/reward": [Step(status, body)]}) as server,
        vc.Client(server.url, retry=FAST) as client,
    ):
        with pytest.raises(error) as info:
            reward(client)
    assert len(server.attempts("/reward")) == 1
    assert info.value.status_code == status and info.value.field == "completion"
    assert info.value.context.attempts == 1 and "completion over" in str(info.value)


def test_fastapi_validation_detail_is_read() -> None:
    body = {"detail": [{"loc": ["body", "items", 0, "task_id"], "msg": "field required", "type": "missing"}]}
    with ScriptedServer({"/reward": [Step(422, body)]}) as server, vc.Client(server.url) as client:
        with pytest.raises(vc.BadRequestError) as info:
            reward(client)
    assert (info.value.code, info.value.field, info.value.message) == (
        "missing",
        "items.0.task_id",
        "field required",
    )


def test_no_retry_storm_attempts_bounded() -> None:
    policy = vc.RetryPolicy(max_attempts=3, backoff_initial=0.01, backoff_max=0.02, total=5.0)
    with ScriptedServer({"/reward": [Step(503, {"detail": "down"})]}) as server:
        with vc.Client(server.url, retry=policy) as client, pytest.raises(vc.ServerError) as info:
            reward(client)
    assert len(server.attempts("/reward")) == 3 and info.value.context.attempts == 3


def test_no_retry_storm_total_time_bounded() -> None:
    policy = vc.RetryPolicy(max_attempts=1000, backoff_initial=0.05, backoff_max=0.1, total=0.6)
    with ScriptedServer({"/reward": [Step(drop=True)]}) as server:
        # The last attempt gets only the budget left, so it may end as a timeout rather than a drop.
        with vc.Client(server.url, retry=policy) as client, pytest.raises(vc.TransportError) as info:
            reward(client)
    # 1,000 attempts allowed, but the 0.6 s budget with >= 0.05 s backoffs leaves room for a dozen:
    # the budget, not the attempt count, ended it, and the backoff kept it from a tight loop.
    assert 2 <= len(server.attempts("/reward")) <= 40
    assert isinstance(info.value.__cause__, httpx.TransportError)
    assert len(server.attempts("/reward")) <= info.value.context.attempts  # a last connect may time out


def test_retry_after_over_cap_gives_up_at_once() -> None:
    policy = vc.RetryPolicy(max_attempts=5, retry_after_max=1.0)
    with ScriptedServer({"/reward": [Step(429, {"detail": "slow down"}, {"Retry-After": "120"})]}) as server:
        with vc.Client(server.url, retry=policy) as client, pytest.raises(vc.RateLimitedError) as info:
            reward(client)
    assert len(server.attempts("/reward")) == 1 and info.value.retry_after == 120


def test_per_call_timeout_then_retry() -> None:
    script = {"/reward": [Step(delay=1.0, body=OK.body), OK]}
    with ScriptedServer(script) as server, vc.Client(server.url, retry=FAST) as client:
        result = client.reward("phyre", "00000:000", "SOLVED", timeout=vc.Timeout(read=0.2))
    # Two attempts: the first was cut at 0.2 s (had the client waited out the 1 s answer, that one
    # attempt would have succeeded on its own).
    assert result.success and len(server.attempts("/reward")) == 2


def test_timeout_exhausted_is_typed() -> None:
    policy = vc.RetryPolicy(max_attempts=2, backoff_initial=0.01, total=5.0)
    with ScriptedServer({"/reward": [Step(delay=0.5, body=OK.body)]}) as server:
        with vc.Client(server.url, retry=policy, timeout=vc.Timeout(read=0.1)) as client:
            with pytest.raises(vc.TimeoutError) as info:
                reward(client)
    assert info.value.context.attempts == 2


def test_connection_refused_is_connect_error() -> None:
    with ScriptedServer({}) as server:
        url = server.url
    policy = vc.RetryPolicy(max_attempts=2, backoff_initial=0.01)
    with vc.Client(url, retry=policy) as client, pytest.raises(vc.ConnectError) as info:
        reward(client)
    assert info.value.context.url == f"{url}/reward"


def test_batch_in_order_with_item_errors_and_split() -> None:
    items = [
        vc.RewardItem("phyre", "missing" if i % 3 == 1 else "00000:000", f"c{i} SOLVED") for i in range(7)
    ]
    with StubService() as server, vc.Client(server.url, max_batch_size=3) as client:
        results = client.reward_batch(items)
    assert len(server.attempts("/reward")) == 3  # 3 + 3 + 1
    assert [isinstance(r, vc.ItemError) for r in results] == [i % 3 == 1 for i in range(7)]
    errors = [r for r in results if isinstance(r, vc.ItemError)]
    assert [e.index for e in errors] == [1, 4] and errors[0].code == "unknown_task"
    assert errors[1].item_id.endswith("-1:1")  # second request, second item
    ok = [r for r in results if isinstance(r, vc.RewardBreakdown)]
    assert ok[0].grounding == pytest.approx(stub_breakdown("x", "c0 SOLVED")["grounding"])


def test_single_item_error_raises() -> None:
    with StubService() as server, vc.Client(server.url) as client, pytest.raises(vc.ItemError) as info:
        client.reward("phyre", "missing", "x")
    assert info.value.code == "unknown_task" and info.value.field == "task_id"


def test_every_endpoint_against_stub() -> None:
    with StubService() as server, vc.Client(server.url) as client:
        assert client.tasks("phyre", split="cross1-train") == StubService.TASKS
        assert client.task("phyre", "00000:001").description == "make green touch blue"
        assert client.image("phyre", "00000:001").startswith(b"\x89PNG")
        prompt = client.prompt("phyre", "00000:001")
        assert "00000:001" in prompt.text and prompt.image_url.endswith("image.png")
        assert client.simulate("phyre", "00000:001", [10, 20, 5], action_space="pixel").solved
        assert client.simulate_batch([vc.SimulateItem("phyre", "00000:001", [1, 2, 3], "pixel")])[0].status == "SOLVED"
        assert client.dqn("phyre", "00000:001", [[1, 2, 3], [4, 5, 6]], action_space="pixel").p_success == (0.5, 0.5)
        assert client.reward_outcome({"env": "phyre", "objects": []}, "text").reward_version == "stub-1"
        assert client.get_reward(["SOLVED"], labels=["00000:001"]).rewards[0] > 1
        assert client.healthz().ok and client.readyz().ok
        with pytest.raises(vc.NotFoundError):
            client.tasks("nope")
    assert server.attempts("/tasks")[0].path == "/tasks?env=phyre&split=cross1-train"
    assert server.attempts("/reward")[0].body == {
        "outcome": {"env": "phyre", "objects": []},
        "completion": "text",
    }


def test_readyz_not_ready_is_one_attempt() -> None:
    with ScriptedServer({"/readyz": [Step(503, {"ready": False, "pool": "warming"})]}) as server:
        with vc.Client(server.url) as client:
            ready = client.readyz()
    assert not ready.ok and ready.status_code == 503 and ready.detail["pool"] == "warming"
    assert len(server.attempts("/readyz")) == 1


def test_async_concurrency_cap_and_retries() -> None:
    script = {"/reward": [Step(503, {"detail": "x"}), *[Step(delay=0.05, body=OK.body)] * 100]}

    async def main(server: ScriptedServer) -> list[vc.RewardBreakdown]:
        async with vc.AsyncClient(server.url, max_concurrency=4, retry=FAST) as client:
            return await asyncio.gather(*(client.reward("phyre", "t", "SOLVED") for _ in range(20)))

    with ScriptedServer(script) as server:
        results = asyncio.run(main(server))
    assert len(results) == 20 and all(r.success for r in results)
    assert server.max_in_flight <= 4
    assert len(server.attempts("/reward")) == 21


def test_async_batch_split_runs_concurrently() -> None:
    async def main(url: str) -> list[vc.RewardBreakdown | vc.ItemError]:
        async with vc.AsyncClient(url, max_batch_size=2) as client:
            return await client.reward_batch([vc.RewardItem("phyre", "00000:000", str(i)) for i in range(5)])

    with StubService() as server:
        results = asyncio.run(main(server.url))
    assert [r.raw["details"]["task"] for r in results] == ["00000:000"] * 5
    assert len(server.attempts("/reward")) == 3


def test_sync_client_thread_safe_cap() -> None:
    from concurrent.futures import ThreadPoolExecutor

    with ScriptedServer({"/reward": [Step(delay=0.05, body=OK.body)]}) as server:
        with vc.Client(server.url, max_concurrency=3) as client, ThreadPoolExecutor(8) as pool:
            results = list(pool.map(lambda _: reward(client), range(12)))
    assert len(results) == 12 and server.max_in_flight <= 3


def test_mock_transport_outer_edge_decoding() -> None:
    """Tolerant decoding: nested breakdowns, bare lists, string errors, `action_status`."""

    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path == "/limits":  # a server without advertised limits: the client's defaults
            return httpx.Response(404, json={"detail": "Not Found"})
        if request.url.path == "/reward":
            return httpx.Response(
                200,
                json=[
                    {"breakdown": {"gated": 1, "grounding": 0.5}},
                    {"error": "boom"},
                    {"code": "worker_crashed", "field": "items.2", "message": "worker died", "status": 503},
                ],
            )
        if request.url.path == "/simulate":
            return httpx.Response(200, json={"outcome": {"action_status": "NOT_SOLVED"}})
        if request.url.path == "/tasks":
            return httpx.Response(200, json=[{"task_id": "a"}, "b"])
        return httpx.Response(200, text="plain prompt", headers={"content-type": "text/plain"})

    with vc.Client("http://vaora.test", transport=httpx.MockTransport(handler)) as client:
        first, second, third = client.reward_batch([vc.RewardItem("phyre", t, "x") for t in "abc"])
        assert first.score == 1.5 and isinstance(second, vc.ItemError) and second.message == "boom"
        assert isinstance(third, vc.ItemError) and (third.code, third.field) == ("worker_crashed", "items.2")
        assert client.simulate("phyre", "a", [1, 2, 3], action_space="pixel").status == "NOT_SOLVED"
        assert client.tasks("phyre") == ["a", "b"]
        assert client.prompt("phyre", "a").text == "plain prompt"


def test_mock_transport_wrong_shapes_raise_decoding_error() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path == "/limits":
            return httpx.Response(404, json={"detail": "Not Found"})
        if request.url.path == "/reward":
            return httpx.Response(200, json={"results": [{"gated": 1}]})  # 1 result for 2 items
        return httpx.Response(200, content=b"not json", headers={"content-type": "application/json"})

    with vc.Client("http://vaora.test", transport=httpx.MockTransport(handler)) as client:
        with pytest.raises(vc.DecodingError, match="1 results for 2 items"):
            client.reward_batch([vc.RewardItem("phyre", "a", "x")] * 2)
        with pytest.raises(vc.DecodingError):
            client.dqn("phyre", "a", [[1, 2, 3]], action_space="pixel")


def test_url_from_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VAORA_URL", "http://10.0.0.9:9000/api")
    client = vc.Client()
    assert str(client._url("/reward")) == "http://10.0.0.9:9000/api/reward"
    client.close()


def test_async_split_batch_failure_raises_the_typed_error() -> None:
    script = {"/reward": [Step(200, {"results": [OK.body, OK.body]}), Step(400, {"detail": "bad item"})]}

    async def main(url: str) -> None:
        async with vc.AsyncClient(url, max_batch_size=2, retry=FAST) as client:
            await client.reward_batch([vc.RewardItem("phyre", "t", "x")] * 4)

    with ScriptedServer(script) as server, pytest.raises(vc.BadRequestError, match="bad item"):
        asyncio.run(main(server.url))


def test_empty_batches_send_nothing() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        raise AssertionError("no request expected")

    with vc.Client("http://vaora.test", transport=httpx.MockTransport(handler)) as client:
        assert client.reward_batch([]) == [] and client.simulate_batch([]) == []

    async def main() -> list:
        async with vc.AsyncClient("http://vaora.test", transport=httpx.MockTransport(handler)) as client:
            return await client.reward_batch([])

    assert asyncio.run(main()) == []


def test_the_default_policy_is_the_outage_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VAORA_RETRY_TOTAL_S", raising=False)
    assert vc.RetryPolicy().total == 600.0 and vc.RetryPolicy().max_attempts is None
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "42.5")
    with vc.Client("http://127.0.0.1:9") as client:  # read when the client is made
        assert client.retry.total == 42.5
    for bad in ("soon", "-1"):
        monkeypatch.setenv("VAORA_RETRY_TOTAL_S", bad)
        with pytest.raises(ValueError, match="VAORA_RETRY_TOTAL_S"):
            vc.RetryPolicy()
    with pytest.raises(ValueError, match="retry forever"):
        vc.RetryPolicy(max_attempts=None, total=None)


def test_retry_after_past_the_budget_gives_up_at_once() -> None:
    policy = vc.RetryPolicy(total=2.0, retry_after_max=60)
    with ScriptedServer({"/reward": [Step(503, {"detail": "restarting"}, {"Retry-After": "30"})]}) as server:
        with vc.Client(server.url, retry=policy) as client, pytest.raises(vc.ServerError):
            reward(client)
    assert len(server.attempts("/reward")) == 1
