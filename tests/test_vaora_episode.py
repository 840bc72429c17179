"""Episode reward: K = 1 is the single-turn reward exactly; later solutions pay less; averaged reasoning."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from service.vaora import REWARD_PRESETS, score
from service.vaora.episode import DEFAULT_DISCOUNT, episode_reward
from sim.outcome import Outcome, SimulationStatus

TRACES = Path(__file__).parent / "data" / "paper_traces"
OUTCOME = Outcome.from_dict(json.loads((TRACES / "phyre_outcome.json").read_text()))
PAPER = (TRACES / "phyre.txt").read_text()
FAILED = replace(OUTCOME, status=SimulationStatus.NOT_SOLVED)


@pytest.mark.parametrize("preset", REWARD_PRESETS)
@pytest.mark.parametrize("outcome", [OUTCOME, FAILED])
def test_one_attempt_is_the_single_turn_reward_exactly(preset: str, outcome: Outcome) -> None:
    turn = score(PAPER, outcome, 0.37, preset=preset)
    episode = episode_reward([turn])
    assert (episode.gated, episode.grounding, episode.score) == (turn.gated, turn.grounding, turn.score)
    assert episode.ended_at == 0 and episode.solved == turn.success


def test_a_later_solution_is_discounted_and_ends_the_episode() -> None:
    miss, hit = score(PAPER, FAILED, 0.1), score(PAPER, OUTCOME, 0.9)
    episode = episode_reward([miss, hit, miss])
    assert episode.ended_at == 1 and episode.solved and episode.turns_scored == 2
    # Same reasoning both turns: the averages equal one turn's terms.
    assert episode.gated == pytest.approx(DEFAULT_DISCOUNT * hit.gated)
    assert episode.grounding == pytest.approx(hit.grounding)
    assert episode_reward([hit]).score > episode.score  # solving at once is strictly best


def test_reasoning_is_averaged_over_the_scored_turns() -> None:
    good, empty = score(PAPER, FAILED, 0.5), score("<action>[51, 39, 23]</action>", OUTCOME, 0.5)
    episode = episode_reward([good, empty], discount=1.0)
    assert episode.grounding == pytest.approx((good.grounding + empty.grounding) / 2)
    assert episode.gated == pytest.approx(0.5 * (1 + (good.placement + empty.placement) / 2
                                                 + (good.collision + empty.collision) / 2))


@pytest.mark.parametrize("discount, solved_at, factor", [
    (0.5, 0, 1.0), (0.5, 1, 0.5), (0.5, 2, 0.25), (0.5, 3, 0.125), (0.9, 2, 0.81), (1.0, 3, 1.0),
])
def test_the_discount_is_paid_once_per_extra_attempt(discount: float, solved_at: int, factor: float) -> None:
    # Hand-worked: a solution at attempt k (0-based) pays discount**k of its gated reward; the same
    # reasoning in every turn makes the averaged terms those of one turn.
    miss, hit = score(PAPER, FAILED, 0.3), score(PAPER, OUTCOME, 0.8)
    episode = episode_reward([miss] * solved_at + [hit, miss], discount=discount)
    assert episode.ended_at == solved_at and episode.solved and episode.turns_scored == solved_at + 1
    assert episode.gated == pytest.approx(factor * 0.8 * (1 + hit.placement + hit.collision))
    assert episode.score == pytest.approx(episode.gated + hit.grounding)
    assert episode.discount == discount and isinstance(episode.discount, float)


def test_no_solution_ends_on_the_last_attempt() -> None:
    turns = [score(PAPER, FAILED, p) for p in (0.2, 0.6)]
    episode = episode_reward(turns)
    assert episode.ended_at == 1 and not episode.solved
    assert episode.gated == pytest.approx(DEFAULT_DISCOUNT * turns[1].gated)


@pytest.mark.parametrize("turns, discount, message", [
    ([], 0.8, r"^an episode needs at least one attempt$"),
    (None, 0.0, r"^discount must be in \(0, 1\], got 0\.0$"),
    (None, 1.5, r"^discount must be in \(0, 1\], got 1\.5$"),
    (None, float("nan"), r"^discount must be in \(0, 1\], got nan$"),
])
def test_bad_episodes_are_refused(turns: list | None, discount: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):  # the service shows these messages to callers
        episode_reward(turns if turns is not None else [score(PAPER, OUTCOME, 0.5)], discount=discount)


def test_the_episode_as_json_has_every_number() -> None:
    miss, hit = score(PAPER, FAILED, 0.3), score(PAPER, OUTCOME, 0.8)
    episode = episode_reward([miss, hit], discount=0.5)
    assert episode.to_dict() == {
        "gated": episode.gated, "grounding": episode.grounding, "score": episode.gated + episode.grounding,
        "ended_at": 1, "solved": True, "turns_scored": 2, "discount": 0.5,
    }
