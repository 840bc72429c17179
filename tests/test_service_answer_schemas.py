"""What the server sends is what OpenAPI documents, key for key, and what the reward code returns.

The answer models (`service.http.schemas`) are written by hand beside the dataclasses they describe
(`service.vaora.breakdown.RewardBreakdown`, `service.vaora.episode.EpisodeReward`), because the JSON
form differs from the dataclass (tuples become lists, `n_bad` a dict by section). These tests keep the
two from drifting apart: every key a real answer carries is a documented field, every required field
is in the answer, and the answer validates against the model.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import httpx
from pydantic import BaseModel

from service.http.schemas import REWARD_EXAMPLE, SIMULATE_EXAMPLE, OutcomeOut, RewardOut
from service.http.schemas.feedback import FEEDBACK_EXAMPLE, EpisodeOut, FeedbackOut, KeyFrameOut
from service.vaora.breakdown import RewardBreakdown
from service.vaora.episode import EpisodeReward


def _documented(model: type[BaseModel], answer: dict[str, Any]) -> None:
    """`answer` has every required field of `model`, no undocumented key, and validates."""
    declared = set(model.model_fields)
    required = {name for name, field in model.model_fields.items() if field.is_required()}
    assert required <= set(answer), f"{model.__name__}: missing {sorted(required - set(answer))}"
    assert set(answer) <= declared, f"{model.__name__}: undocumented {sorted(set(answer) - declared)}"
    model.model_validate(answer)


def test_a_reward_answer_is_the_breakdown_plus_the_documented_extras(http: httpx.Client) -> None:
    for expert in ("sim", "none", "dqn"):
        response = http.post("/reward", json={**REWARD_EXAMPLE, "expert": expert})
        assert response.status_code == 200, response.text
        answer = response.json()
        _documented(RewardOut, answer)
        breakdown = {f.name for f in fields(RewardBreakdown)}
        assert breakdown <= set(answer)  # every component the reward code computes reaches the caller
        assert set(answer["details"]) == {"scene", "collision", "placement", "action", "truncated", "n_bad",
                                          "omitted"}


def test_a_simulate_answer_is_the_documented_outcome(http: httpx.Client) -> None:
    response = http.post("/simulate", json=SIMULATE_EXAMPLE)
    assert response.status_code == 200, response.text
    _documented(OutcomeOut, response.json())


def test_a_feedback_answer_and_its_episode_are_documented(http: httpx.Client) -> None:
    response = http.post("/feedback", json=FEEDBACK_EXAMPLE)
    assert response.status_code == 200, response.text
    answer = response.json()
    _documented(FeedbackOut, answer)
    for frame in answer["frames"]:
        _documented(KeyFrameOut, frame)
    _documented(RewardOut, answer["reward"])
    _documented(OutcomeOut, answer["outcome"])
    assert answer["episode"] is None  # the example's first attempt is a bare action: no episode reward
    episode_fields = {f.name for f in fields(EpisodeReward)}
    assert set(EpisodeOut.model_fields) == episode_fields, "EpisodeOut and EpisodeReward name the same fields"
    both = {**FEEDBACK_EXAMPLE, "attempts": [FEEDBACK_EXAMPLE["attempts"][1]] * 2}
    response = http.post("/feedback", json=both)
    assert response.status_code == 200, response.text
    _documented(EpisodeOut, response.json()["episode"])
