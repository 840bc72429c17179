"""vaora_client.verifiers with verifiers 0.4's own Task/Trace scoring against a real server: the rubric's
rewards and metrics equal `/reward` (single-turn) and `/feedback`'s episode reward (multi-turn)."""

from __future__ import annotations

import asyncio
import base64

import httpx
import pytest

pytest.importorskip("verifiers", reason="verifiers runs in `make test-integrations` (.venv-verifiers)")

import verifiers.v1 as vf  # noqa: E402
from verifiers.v1.graph import MessageNode  # noqa: E402
from verifiers.v1.trace import AgentInfo, TraceTask  # noqa: E402

from tests.conftest import Server, free_port  # noqa: E402
from vaora_client.verifiers import VaoraEnv, VaoraTaskset, load_environment, rubric_weights  # noqa: E402

TASK = "00006:166"
WRONG = "<action>[20, 20, 10]</action>"
RIGHT = "<scene_answer>[GREEN BALL] is at [LEFT] [71, 94] with size [24]</scene_answer> <action>[51, 39, 23]</action>"


def rollout(task: vf.Task, replies: list[str]) -> vf.Trace:
    """A finished trace of `replies` to the task's prompt, as a harness would leave it."""
    nodes = [MessageNode(message=task.data.prompt[0])]
    for reply in replies:
        nodes.append(MessageNode(parent=len(nodes) - 1, message=vf.AssistantMessage(content=reply), sampled=True))
    return vf.Trace(task=TraceTask(type="VaoraTask", data=task.data), agent=AgentInfo(config=vf.AgentConfig()),
                    nodes=nodes)


def first_task(taskset: VaoraTaskset, task_id: str = TASK) -> vf.Task:
    (task,) = taskset.take(1)
    return task.with_data(task_id=task_id, id=task_id)


def test_the_taskset_loads_prompts_and_images_from_the_service(server: Server) -> None:
    taskset = load_environment("phyre", split="cross1-test", base_url=server.url, reward="vaora")
    tasks = list(taskset.take(2))
    ids = httpx.get(server.url + "/tasks", params={"split": "cross1-test"}, timeout=30).json()["task_ids"][:2]
    assert [t.data.task_id for t in tasks] == ids
    (message,) = tasks[0].data.prompt
    text, image = message.content[0], message.content[1]
    prompt = httpx.get(f"{server.url}/tasks/phyre/{ids[0]}/prompt", timeout=30).json()["prompt"]
    assert prompt.startswith(text.text)
    png = httpx.get(f"{server.url}/tasks/phyre/{ids[0]}/image.png", timeout=30).content
    assert base64.b64decode(image.image_url.url.removeprefix("data:image/png;base64,")) == png


def test_a_single_turn_rollout_is_scored_as_reward(server: Server) -> None:
    task = first_task(load_environment(base_url=server.url, reward="vaora", expert="sim"))
    trace = rollout(task, [RIGHT])
    asyncio.run(task.score(trace))
    want = httpx.post(server.url + "/reward", json={"task_id": TASK, "completion": RIGHT, "expert": "sim",
                                                    "reward": "vaora"}, timeout=60).json()
    assert trace.rewards["vaora_gated"].score == pytest.approx(want["gated"])
    assert trace.rewards["vaora_grounding"].score == pytest.approx(want["grounding"])
    for name in ("placement", "collision", "p_success"):
        assert trace.metrics[f"vaora_{name}"] == pytest.approx(want[name])
    assert trace.metrics["vaora_success"] == 1.0 and want["success"] is True
    assert trace.reward == pytest.approx(want["score"])  # the weighted sum is the service's score


def test_a_multi_turn_rollout_is_scored_as_the_feedback_episode(server: Server) -> None:
    task = first_task(load_environment(base_url=server.url, expert="sim", multi_turn=True, max_attempts=3))
    trace = rollout(task, [WRONG, RIGHT])
    asyncio.run(task.score(trace))
    episode = httpx.post(server.url + "/feedback", timeout=60, json={
        "task_id": TASK, "expert": "sim", "attempts": [{"completion": WRONG}, {"completion": RIGHT}]}).json()["episode"]
    assert trace.rewards["vaora_gated"].score == pytest.approx(episode["gated"]) == pytest.approx(0.8)
    assert trace.reward == pytest.approx(episode["score"])


def test_the_rubric_weighs_as_the_preset() -> None:
    assert rubric_weights("vaora") == {"vaora_gated": 1.0, "vaora_grounding": 1.0}
    assert rubric_weights("eg") == rubric_weights("binary") == {"vaora_gated": 1.0, "vaora_grounding": 0.0}
    task = VaoraTaskset.task_type()
    assert {fn.__name__ for fn in task(task.data_type()(env="phyre", task_id=TASK)).hooks("reward")} == {
        "vaora_gated", "vaora_grounding"}
    assert issubclass(VaoraEnv, vf.SingleAgentEnv)


def test_a_service_outage_fails_the_rollout_instead_of_scoring_zero(server: Server, monkeypatch) -> None:
    task = first_task(load_environment(base_url=server.url, expert="sim"))
    monkeypatch.setenv("VAORA_RETRY_TOTAL_S", "1")  # the client's outage budget, read when a client is made
    down = task.with_data()
    down.settings = down.settings.model_copy(update={"base_url": f"http://127.0.0.1:{free_port()}"})
    trace = rollout(down, [RIGHT])
    with pytest.raises(vf.TaskError):
        asyncio.run(down.score(trace))
    assert trace.rewards.get("vaora_gated") is None  # seeded as unscored, never a 0


@pytest.mark.parametrize(("kwargs", "needle"), [({"max_attempts": 0}, "max_attempts"),
                                                ({"max_attempts": 17}, "max_attempts"),
                                                ({"discount": 0.0}, "discount")])
def test_impossible_episode_settings_are_refused(kwargs: dict, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        load_environment(**kwargs)
