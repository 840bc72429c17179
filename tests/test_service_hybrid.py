"""`expert: "hybrid"` in the service: /dqn and /reward on a real server, its settings, its rollout budget."""

from __future__ import annotations

import json
from pathlib import Path

import httpx
import numpy as np
import pytest
from conftest import shipped_split
from pydantic import ValidationError

from expert.cache import SOLVED, status_of
from expert.mc import jittered
from expert.validity import valid_mask
from service.errors import ItemError
from service.http.edge import decode
from service.http.edge.types import Decoded
from service.http.limits import Limits
from service.settings import Settings
from sim.phyre.tasks import load_scene

DEV = json.loads((Path(__file__).parent / "data/expert_dev_actions.json").read_text())["tasks"]
TASK = DEV[0]["task_id"]
ACTIONS = DEV[0]["solved"][:2] + DEV[0]["failed"][:2] + [[1.5, 0.5, 0.5]]  # the last is INVALID
K, PRIOR = 4, 2.0  # the defaults of VAORA_HYBRID_K, VAORA_HYBRID_PRIOR


def _solving_copies(task_id: str, action: list[float], k: int = K) -> int:
    copies = jittered(action, k)
    ok = valid_mask(load_scene(task_id), copies)
    return sum(bool(v) and status_of(task_id, c) == SOLVED for c, v in zip(copies, ok, strict=True))


def test_dqn_hybrid_is_the_learned_p_refined_by_the_mc_copies(http: httpx.Client) -> None:
    body = {"task_id": TASK, "actions": ACTIONS}
    learned = http.post("/dqn", json=body)
    hybrid = http.post("/dqn", json={**body, "expert": "hybrid"})
    assert learned.status_code == 200 and hybrid.status_code == 200, hybrid.text
    answer = hybrid.json()
    assert (answer["expert"], answer["expert_split"]) == ("hybrid", shipped_split())
    p_learned, p = np.asarray(learned.json()["p_success"]), np.asarray(answer["p_success"])
    solved = np.asarray([_solving_copies(TASK, a) for a in ACTIONS[:-1]])
    assert np.allclose(p[:-1], (PRIOR * p_learned[:-1] + solved) / (PRIOR + K), rtol=0, atol=1e-12)
    assert p[-1] == 0.0 and solved.sum() > 0
    again = http.post("/dqn", json={"task_id": TASK, "actions": ACTIONS[1:3], "expert": "hybrid"}).json()
    assert again["p_success"] == answer["p_success"][1:3]  # batching does not move p


def test_hybrid_names_its_split(http: httpx.Client) -> None:
    body = {"task_id": TASK, "actions": ACTIONS[:1], "expert": "hybrid", "expert_split": "cross1-test"}
    r = http.post("/dqn", json=body)
    assert r.status_code == 200, r.text
    assert r.json()["expert_split"] == "cross1"


def test_reward_gated_by_the_hybrid(http: httpx.Client) -> None:
    item = {"task_id": TASK, "completion": "<action>[128, 30, 10]</action>", "expert": "hybrid"}
    r = http.post("/reward", json=item)
    assert r.status_code == 200, r.text
    answer = r.json()
    assert (answer["expert"], answer["expert_split"]) == ("hybrid", shipped_split())
    p = http.post("/dqn", json={"task_id": TASK, "actions": [[128, 30, 10]], "action_space": "pixel",
                                "expert": "hybrid"}).json()["p_success"][0]
    assert answer["p_success"] == p
    episode = {"task_id": TASK, "expert": "hybrid", "frames": False,
               "attempts": [{"completion": item["completion"]}]}
    fed = http.post("/feedback", json=episode)
    assert fed.status_code == 200, fed.text
    assert fed.json()["reward"] == answer  # one attempt: /reward's answer, gated by the hybrid


@pytest.mark.parametrize(("route", "body", "field"), [
    ("/dqn", {"task_id": TASK, "actions": ACTIONS[:1], "expert": "hybird"}, "expert"),
    ("/dqn", {"task_id": TASK, "actions": ACTIONS[:1], "expert": "hybrid", "expert_split": "cross9"},
     "expert_split"),
    ("/dqn", {"task_id": TASK, "actions": ACTIONS[:1], "expert": "hybrid", "hybrid_k": 8}, "hybrid_k"),
    ("/reward", {"task_id": TASK, "completion": "<action>[1, 2, 3]</action>", "expert": "Hybrid"}, "expert"),
    ("/reward", {"env": "vtools", "task_id": "Basic", "completion": "<action>[1, 2]</action>",
                 "expert": "hybrid"}, "expert"),
])
def test_bad_choices_are_422_naming_the_field(http: httpx.Client, route: str, body: dict, field: str) -> None:
    r = http.post(route, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["error"]["field"] == field


def test_budget_refusal_counts_the_hybrid_rollouts(http: httpx.Client) -> None:
    limits = http.get("/limits").json()
    assert (limits["hybrid_k"], limits["hybrid_prior"]) == (K, PRIOR)
    most = limits["max_mc_rollouts"] // K
    body = {"task_id": TASK, "actions": [[0.5, 0.5, 0.5]] * (most + 1), "expert": "hybrid"}
    r = http.post("/dqn", json=body)
    assert r.status_code == 413, r.text
    error = r.json()["error"]
    assert error["field"] == "actions"
    assert "VAORA_HYBRID_K" in error["message"] and f"limit {most}" in error["message"]


@pytest.mark.parametrize(("expert", "k"), [("mc", 16), ("hybrid", 4), ("hybrid", 64)])
def test_budget_edge_is_k_rollouts_per_action(expert: str, k: int) -> None:
    limits = Limits.of(Settings(mc_k=k, hybrid_k=k))
    most = limits.max_mc_rollouts // k
    for n, ok in ((most, True), (most + 1, False)):
        raw = json.dumps({"task_id": TASK, "actions": [[0.5, 0.5, 0.5]] * n, "expert": expert}).encode()
        decoded = decode("dqn", raw, limits)
        if ok:
            assert isinstance(decoded, Decoded) and decoded.entries[0].expert.option(f"{expert}_k") == k
        else:
            assert isinstance(decoded, ItemError) and decoded.code == "limit_exceeded"


def test_the_hybrid_choice_carries_its_settings() -> None:
    limits = Limits.of(Settings(hybrid_k=7, hybrid_prior=0.5, mc_sigma=0.03, expert_split="cross2"))
    raw = json.dumps({"task_id": TASK, "actions": [[0.5, 0.5, 0.5]], "expert": "hybrid"}).encode()
    choice = decode("dqn", raw, limits).entries[0].expert
    got = (choice.name, choice.split, *(choice.option(s) for s in ("hybrid_k", "mc_sigma", "hybrid_prior")))
    assert got == ("hybrid", "cross2", 7, 0.03, 0.5)


@pytest.mark.parametrize("setting", [{"hybrid_k": 0}, {"hybrid_k": 257}, {"hybrid_prior": -1.0},
                                     {"hybrid_prior": float("nan")}, {"hybrid_prior": float("inf")}])
def test_bad_hybrid_settings_are_refused(setting: dict) -> None:
    with pytest.raises(ValidationError, match=next(iter(setting))):
        Settings(**setting)


def test_a_chunks_hybrid_items_share_one_learned_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    import expert
    from service.work import run_job
    from service.work.reward import prepare_chunk
    from service.work.state import worker_state

    split = shipped_split()
    limits = Limits.of(Settings(expert_split=split))
    pixels = [[128, 30, 10], [60, 200, 20], [100, 40, 8]]
    items = [{"task_id": TASK, "completion": f"<action>{a}</action>", "expert": "hybrid"} for a in pixels]
    jobs = list(decode("reward", json.dumps({"items": items}).encode(), limits).entries)
    gate = worker_state().gate
    model = gate.learned_model(split)
    calls: list[int] = []
    original = model.p_success

    def counted(*args: object, **kwargs: object) -> np.ndarray:
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(model, "p_success", counted)
    gate._p_cache.clear()
    prepare_chunk(jobs)
    answers = [run_job(job).data for job in jobs]
    assert len(calls) == 1  # one learned pass for the chunk; the rollouts ran per item
    # The gate's own learned model: its scene features are cached, and features encoded under another
    # torch thread count (another test's) may differ in the last bits.
    direct = expert.HybridExpert(model, k=K, prior=PRIOR)
    for answer, action in zip(answers, pixels, strict=True):
        assert answer["expert"] == "hybrid"
        if answer["status"] == "INVALID":
            assert answer["p_success"] == 0.0
        else:
            want = direct.p_success(TASK, np.asarray([action], dtype=np.float64), "pixel")[0]
            assert answer["p_success"] == want
