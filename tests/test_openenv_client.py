"""openenv-core's own client and validator against `vaora serve`: GenericEnvClient plays episodes over
/ws (a wrong then a right attempt, state) and openenv-core's HTTP request/response models carry one
over HTTP; every number equals `/feedback` for the same attempts."""

from __future__ import annotations

import httpx
import pytest

pytest.importorskip("openenv", reason="openenv-core runs in `make test-integrations` (.venv-openenv)")

from openenv.core.env_server.types import (  # noqa: E402
    ResetRequest,
    ResetResponse,
    State,
    StepRequest,
    StepResponse,
)
from openenv.core.generic_client import GenericEnvClient  # noqa: E402

from tests.conftest import Server  # noqa: E402

TASK = "00006:166"
WRONG = "<action>[20, 20, 10]</action>"
RIGHT = "<scene_answer>[GREEN BALL] is at [LEFT] [71, 94] with size [24]</scene_answer> <action>[51, 39, 23]</action>"


def feedback(server: Server, attempts: list[dict]) -> dict:
    response = httpx.post(server.url + "/feedback", timeout=60,
                          json={"task_id": TASK, "expert": "sim", "attempts": attempts})
    assert response.status_code == 200, response.text
    return response.json()


def test_generic_env_client_plays_an_episode_over_the_socket(server: Server) -> None:
    with GenericEnvClient(base_url=server.url, message_timeout_s=120).sync() as env:
        start = env.reset(task_id=TASK, expert="sim", max_attempts=3)
        assert start.reward is None and start.done is False
        prompt = httpx.get(f"{server.url}/tasks/phyre/{TASK}/prompt", timeout=30).json()["prompt"]
        assert start.observation["prompt"] == prompt and start.observation["image"]
        attempts = []
        for completion, done in ((WRONG, False), (RIGHT, True)):
            attempts.append({"completion": completion})
            result = env.step({"completion": completion})
            expected = feedback(server, attempts)
            assert result.reward == pytest.approx(expected["episode"]["score"]) and result.done is done
            assert result.observation["text"] == expected["text"]
            assert result.observation["metadata"]["reward"] == expected["reward"]
        # The simulator as the expert (p = 1), solved on attempt 2: gated = 0.8^(2-1).
        assert expected["episode"]["gated"] == pytest.approx(0.8)
        state = env.state()
        State.model_validate(state)  # openenv-core's State model reads our state
        assert state["step_count"] == 2 and state["attempts"] == attempts and state["done"]
        with pytest.raises(RuntimeError, match="SESSION_ERROR"):  # a typed error, the socket kept
            env.step({"completion": RIGHT})
        assert env.state()["step_count"] == 2


def test_generic_env_client_gets_typed_errors(server: Server) -> None:
    with GenericEnvClient(base_url=server.url, message_timeout_s=120).sync() as env:
        with pytest.raises(RuntimeError, match="SESSION_ERROR"):
            env.step({"completion": WRONG})  # before any reset
        with pytest.raises(RuntimeError, match=r"unknown PHYRE task_id.*VALIDATION_ERROR|code: VALIDATION"):
            env.reset(task_id="99999:999")
        with pytest.raises(RuntimeError, match="VALIDATION_ERROR"):
            env.reset(task_id=TASK, max_attemps=2)  # a typo is refused, not ignored
        assert env.reset(task_id=TASK).observation["task_id"] == TASK  # and the socket still works


def test_openenv_models_carry_an_episode_over_http(server: Server) -> None:
    with httpx.Client(base_url=server.url, timeout=120) as http:
        reset = http.post("/reset", json={**ResetRequest().model_dump(exclude_none=True),
                                          "task_id": TASK, "expert": "sim"})
        start = ResetResponse.model_validate(reset.json())  # extra="forbid": exactly openenv-core's shape
        episode_id = start.observation["episode_id"]
        attempts = []
        for completion in (WRONG, RIGHT):
            attempts.append({"completion": completion})
            request = StepRequest(action={"completion": completion}, episode_id=episode_id)
            step = StepResponse.model_validate(http.post("/step", json=request.model_dump(exclude_none=True)).json())
            assert step.reward == pytest.approx(feedback(server, attempts)["episode"]["score"])
        assert step.done
        state = State.model_validate(http.get("/state", params={"episode_id": episode_id}).json())
        assert state.step_count == 2 and state.episode_id == episode_id


def test_openenv_harness_session_forwards_the_episode_reward(server: Server) -> None:
    """openenv-core's StepEnvSessionAdapter (the resource session TRL 1.20's experimental
    HarnessAsyncGRPOTrainer consumes): its verify() forwards the last step's reward, the episode's."""
    from openenv.core.env_server.mcp_types import Tool
    from openenv.core.harness import StepEnvSessionAdapter

    attempt = Tool(name="attempt", description="one attempt", input_schema={
        "type": "object", "properties": {"completion": {"type": "string"}}, "required": ["completion"]})
    session = StepEnvSessionAdapter(
        GenericEnvClient(base_url=server.url, message_timeout_s=120), tool_specs=[attempt],
        action_builder=lambda name, arguments: {"completion": arguments["completion"]},
        initial_messages_builder=lambda result, task: [{"role": "user", "content": result.observation["prompt"]}],
        reset_kwargs={"task_id": TASK, "expert": "sim"})
    try:
        assert session.initial_messages()[0]["content"].startswith("You are a physics reasoning agent")
        assert not session.call_tool("attempt", {"completion": WRONG}).done
        assert session.call_tool("attempt", {"completion": RIGHT}).done
        verdict = session.verify([])
    finally:
        session.close()
    expected = feedback(server, [{"completion": WRONG}, {"completion": RIGHT}])["episode"]
    assert verdict.env_reward == pytest.approx(expected["score"]) and verdict.done
    assert verdict.metrics["step_count"] == 2


def test_openenv_runtime_validator_passes_but_for_its_mcp_shim(server: Server) -> None:
    from openenv.cli._validation import validate_running_environment

    report = validate_running_environment(server.url, timeout_s=30)
    failed = {c["id"] for c in report["criteria"] if not c["passed"]}
    # /mcp is MCP's streamable-HTTP transport (docs/mcp.md), which answers a bare `{}` with a JSON-RPC
    # error (400), where the validator expects openenv-core's own JSON-RPC shim to answer 200.
    assert failed == {"mcp_endpoint"}, report
