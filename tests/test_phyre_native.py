"""The native PHYRE core: PHYRE's own results on the hardest templates, batches, early exits, bad input."""

from __future__ import annotations

from functools import cache

import pytest

import phyre_native
import sim
import sim.phyre.native as native
import sim.phyre.rollout as rollout
from sim.phyre.actions import map_action
from sim.phyre.tasks import load_scene
from reference import phyre_dev_rows, phyre_reference

REFERENCE = phyre_reference()
# The templates where Box2D builds part ways most with PHYRE's (pybox2d 2.3.10 missed most there).
HARDEST = ("00000", "00004", "00010", "00018", "00021")
ENGINE = native.NativeEngine()


@cache
def regression_rows() -> tuple[dict, ...]:
    """The dev set's known and perturbed solutions on the hardest templates, with PHYRE's results."""
    return tuple(r for r in phyre_dev_rows() if r["task_id"][:5] in HARDEST and r["source"] != "uniform")


def _status(run: rollout.Rollout) -> str:
    if run.invalid_reason is not None:
        return "INVALID"
    assert run.trace is not None
    return "SOLVED" if run.trace.solved else "NOT_SOLVED"


def test_the_native_core_is_the_default_phyre_engine() -> None:
    assert isinstance(rollout.ENGINE, native.NativeEngine)
    # Box2D 2.3.2 as pybox2d's sdist carries it: its Common/b2Settings.cpp still says {2, 3, 0}.
    assert phyre_native.BOX2D_VERSION == (2, 3, 0)


# Box2D 2.3.2 is not PHYRE's Box2D (docs/phyre.md "Box2D"): near a solution a few rollouts part
# ways. What must hold: INVALID is decided before any physics, and the first body the ball touches
# comes before differences can grow; the status may differ on a small share only.
MIN_STATUS_AGREEMENT = 0.97
MIN_FIRST_CONTACT_AGREEMENT = 0.995


def test_statuses_and_first_contacts_near_solutions_agree_with_real_phyre() -> None:
    rows = regression_rows()
    by_task: dict[str, list[dict]] = {}
    for row in rows:
        by_task.setdefault(row["task_id"], []).append(row)
    status_same, invalid_same, contact_same = [], [], []
    for task_id, task_rows in by_task.items():
        runs = rollout.run_many(task_id, [r["action"] for r in task_rows], "normalized")
        for row, run in zip(task_rows, runs, strict=True):
            status = _status(run)
            status_same.append(status == row["status"])
            if "INVALID" in (status, row["status"]):
                invalid_same.append(status == row["status"])
            else:
                assert run.trace is not None
                contact = run.trace.first_contact[0] if run.trace.first_contact else None
                contact_same.append(contact == row["first_contact_body"])
    assert len(rows) >= 1000 and len(invalid_same) >= 100 and len(contact_same) >= 500
    assert all(invalid_same)
    assert sum(status_same) / len(status_same) >= MIN_STATUS_AGREEMENT
    assert sum(contact_same) / len(contact_same) >= MIN_FIRST_CONTACT_AGREEMENT


def _items(rows: list[dict]) -> list[tuple]:
    out = []
    for row in rows:
        mapped = map_action(row["action"], "normalized")
        scene = load_scene(row["task_id"])
        out.append((scene, rollout.ball_body(scene, mapped.ball)))
    return out


def test_many_actions_in_one_call_equal_one_call_each() -> None:
    task_id = regression_rows()[0]["task_id"]
    rows = [r for r in regression_rows() if r["task_id"] == task_id and r["status"] != "INVALID"][:12]
    items = _items(rows)
    scene = items[0][0]
    together = ENGINE.rollouts(scene, [body for _, body in items], rollout.MAX_STEPS)
    alone = [ENGINE.rollout(scene, body, rollout.MAX_STEPS) for _, body in items]
    assert together == alone
    actions = [r["action"] for r in rows] + [[2.0, 0.5, 0.5]]
    assert rollout.simulate_many(task_id, actions) == [rollout.simulate(task_id, a) for a in actions]


def test_early_exits_save_steps_and_change_no_result(monkeypatch: pytest.MonkeyPatch) -> None:
    rows = [r for r in regression_rows() if r["status"] != "INVALID"][::10][:80]
    items = _items(rows)

    def raw(scene, body) -> list[int]:
        ints, floats, touched, _ = native._cached_task(scene).rollouts(
            list(native._ball(body)), rollout.MAX_STEPS, 0, native.SLEEP_CHECK_EVERY,
            native.STOP_WHEN_DECIDED)
        return [*ints, *floats, *touched]

    fast = [raw(s, b) for s, b in items]
    monkeypatch.setattr(native, "SLEEP_CHECK_EVERY", 10**9)
    monkeypatch.setattr(native, "STOP_WHEN_DECIDED", False)
    slow = [raw(s, b) for s, b in items]
    stepped = native.STEPPED
    # With no early exit every step runs: one more than the solving step's index, or all of them.
    assert all(s[stepped] == min(s[native.STEPS] + 1, rollout.MAX_STEPS) for s in slow)
    saved = [f[stepped] < s[stepped] for f, s in zip(fast, slow, strict=True)]
    assert sum(saved) >= len(items) // 4  # the exits do fire...
    for f, s in zip(fast, slow, strict=True):  # ...and every other number is the same, NaN for NaN
        assert [x for i, x in enumerate(f) if i != stepped] == pytest.approx(
            [x for i, x in enumerate(s) if i != stepped], abs=0, nan_ok=True)


def test_frames_record_every_body_including_the_ball() -> None:
    row = REFERENCE["solutions"][0]
    run = rollout.run(row["task_id"], row["action"], "normalized", frame_every=10)
    frames = run.trace.frames
    assert frames[0].step == 0 and frames[-1].step == run.trace.steps
    assert all(len(f.poses) == len(run.scene.bodies) + 1 for f in frames)
    assert [f.step for f in frames[:-1]] == list(range(0, run.trace.steps, 10))[: len(frames) - 1]
    assert sim.get("phyre").render_gif(row["task_id"], row["action"], "normalized")[:6] == b"GIF89a"


def test_bad_input_is_a_clear_error() -> None:
    scene = load_scene("00000:000")
    with pytest.raises(ValueError, match="ball"):
        ENGINE.rollout(scene, scene.bodies[0], rollout.MAX_STEPS)  # a wall, not a ball the user places
    with pytest.raises(ValueError, match="action body"):
        ENGINE.rollout(scene, None, rollout.MAX_STEPS)
    with pytest.raises(ValueError, match="length"):
        phyre_native.Task([1], [0.0, 0.0], [0], [1.0], [0], [], [0], 0, 0)
    with pytest.raises(ValueError, match="goal"):
        phyre_native.Task([1], [0.0, 0.0, 0.0], [0], [1.0], [0], [], [0], 0, 3)
    with pytest.raises(ValueError, match="polygon"):
        phyre_native.Task([1], [0.0, 0.0, 0.0], [0], [-1.0], [2], [0.0, 0.0, 1.0, 0.0], [0], 0, 0)
    with pytest.raises(ValueError, match="triples"):
        native._cached_task(scene).rollouts([1.0, 2.0], 10, 0, 1, True)


def test_the_engine_is_named_once_and_unknown_names_are_refused() -> None:
    assert isinstance(rollout.make_engine("native"), native.NativeEngine)
    assert type(rollout.make_engine("pybox2d")).__name__ == "Box2DEngine"
    with pytest.raises(ValueError, match="native"):
        rollout.make_engine("bullet")
    assert rollout.run_many("00000:000", [], "normalized") == []
