"""The episode store: its session limit, idle timeout, one step at a time, typed refusals."""

from __future__ import annotations

import pytest

from service.errors import RETRYABLE_CODES, STATUS_OF_CODE
from service.sessions import Episode, EpisodeSpec, SessionError, SessionStore


class Clock:
    """A clock the test moves by hand (no sleeping)."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def episode(episode_id: str, max_attempts: int = 2) -> Episode:
    return Episode(episode_id, EpisodeSpec("phyre", "00000:000", max_attempts), "prompt", "png")


def code_of(call) -> str:
    with pytest.raises(SessionError) as info:
        call()
    return info.value.error.code


def test_capacity_is_a_typed_retryable_refusal_and_frees_on_drop() -> None:
    store = SessionStore(max_sessions=2, idle_timeout_s=60, clock=Clock())
    store.add(episode("a"))
    store.add(episode("b"))
    with pytest.raises(SessionError) as info:
        store.add(episode("c"))
    error = info.value.error
    assert error.code == "capacity_reached" and "VAORA_MAX_SESSIONS" in error.message and "2" in error.message
    assert error.status == 503 and error.code in RETRYABLE_CODES
    assert store.drop("a") and not store.drop("a")
    store.add(episode("c"))
    assert len(store) == 2 and "c" in store and "a" not in store


def test_idle_episodes_are_reaped_and_a_call_restarts_the_idle_clock() -> None:
    clock = Clock()
    store = SessionStore(max_sessions=4, idle_timeout_s=60, clock=clock)
    store.add(episode("old"))
    store.add(episode("kept"))
    clock.now += 50
    store.get("kept")  # touched at +50: idle until +110
    clock.now += 20  # +70: "old" has been idle 70 s > 60
    assert store.reap() == ["old"]
    assert code_of(lambda: store.get("old")) == "unknown_episode"
    assert store.get("kept").id == "kept"
    clock.now += 61
    assert code_of(lambda: store.get("kept")) == "unknown_episode"  # reaped lazily by the call itself
    assert len(store) == 0


def test_an_idle_episode_frees_its_slot_for_a_new_one() -> None:
    clock = Clock()
    store = SessionStore(max_sessions=1, idle_timeout_s=10, clock=clock)
    store.add(episode("a"))
    assert code_of(lambda: store.add(episode("b"))) == "capacity_reached"
    clock.now += 11
    store.add(episode("b"))
    assert "a" not in store and "b" in store


def test_one_step_at_a_time_and_a_running_step_is_never_reaped() -> None:
    clock = Clock()
    store = SessionStore(max_sessions=2, idle_timeout_s=10, clock=clock)
    store.add(episode("a"))
    taken = store.begin("a")
    assert code_of(lambda: store.begin("a")) == "episode_busy"
    clock.now += 100  # a slow step: the episode is busy, so not idle
    assert store.reap() == []
    store.finish(taken.with_attempt({"action": [1, 2, 3]}, {"status": "NOT_SOLVED"}))
    assert store.begin("a").attempts == ({"action": [1, 2, 3]},)
    store.abort("a")
    assert store.get("a").attempts == ({"action": [1, 2, 3]},)  # abort keeps what was stored
    store.begin("a")  # free again after abort


def test_episode_ids_given_must_be_free_and_bounded() -> None:
    store = SessionStore(max_sessions=4, idle_timeout_s=10, clock=Clock())
    store.add(episode("mine"))
    assert code_of(lambda: store.new_id("mine")) == "episode_exists"
    assert code_of(lambda: store.new_id("x" * 256)) == "invalid"
    assert store.new_id("other") == "other"
    fresh = {store.new_id() for _ in range(3)}
    assert len(fresh) == 3 and all(len(i) == 32 for i in fresh)


def test_done_is_solved_or_out_of_attempts() -> None:
    first = episode("a", max_attempts=2)
    assert not first.done
    missed = first.with_attempt({"action": [1, 1, 1]}, {"status": "NOT_SOLVED"})
    assert not missed.done and not missed.solved
    assert missed.with_attempt({"action": [2, 2, 2]}, {"status": "INVALID"}).done  # 2 of 2 used
    solved = first.with_attempt({"action": [3, 3, 3]}, {"status": "SOLVED"})
    assert solved.done and solved.solved


def test_session_codes_have_statuses() -> None:
    for code, status in (("capacity_reached", 503), ("unknown_episode", 404), ("episode_busy", 409),
                         ("episode_exists", 409), ("episode_done", 409), ("no_episode", 409)):
        assert STATUS_OF_CODE[code] == status


@pytest.mark.parametrize(("sessions", "idle"), [(0, 10), (1, 0), (1, -1)])
def test_the_store_refuses_impossible_limits(sessions: int, idle: float) -> None:
    with pytest.raises(ValueError):
        SessionStore(sessions, idle)
