"""PHYRE ball tier: tasks, action mapping, rollouts (the native core, or pybox2d), pictures, prompt."""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources

from sim import render
from sim.outcome import Outcome
from sim.phyre.actions import ACTION_SPACES, map_action
from sim.phyre.rollout import ball_body, default_engine_name, make_engine, outcome_of, run, simulate
from sim.phyre.tasks import all_task_ids, load_scene, split_names, split_task_ids
from sim.replay import Replay
from sim.scene import Body, Scene

__all__ = ["PhyreEnvironment", "simulate"]


class PhyreEnvironment:
    """The PHYRE ball tier as an `sim.registry.Environment`."""

    name = "phyre"
    action_spaces = ACTION_SPACES

    def __init__(self, engine: str | None = None) -> None:
        """`engine`: "native" or "pybox2d" (`sim.phyre.rollout.ENGINES`); None: the native core when installed."""
        self.engine_name = engine or default_engine_name()  # what runs, named (never silent)
        self._engine = None if engine is None else make_engine(engine)

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """All 2,500 ids, or a split's (see `splits()`)."""
        return all_task_ids() if split is None else split_task_ids(split)

    def splits(self) -> tuple[str, ...]:
        """Split names: full, the paper's cross1-3 train/test, PHYRE's within/cross folds 0-9."""
        return split_names()

    def scene(self, task_id: str) -> Scene:
        """The initial scene."""
        return load_scene(task_id)

    def simulate(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> Outcome:
        """Run one ball action (`tool` is ignored: PHYRE has one action object)."""
        return simulate(task_id, action, action_space, engine=self._engine)

    def _ball(self, task_id: str, action: Sequence[float] | None, action_space: str | None) -> Body | None:
        if action is None:
            return None
        mapped = map_action(action, action_space or "normalized")
        return None if mapped.ball is None else ball_body(load_scene(task_id), mapped.ball)

    def render_png(
        self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
        tool: str | None = None,
    ) -> bytes:
        """The initial scene as a 256x256 PNG in PHYRE's colours, with the ball if given."""
        return render.png(load_scene(task_id), self._ball(task_id, action, action_space))

    def replay(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> Replay:
        """Run one ball action keeping frames every `render.GIF_FRAME_EVERY` steps (`tool` is ignored)."""
        rollout = run(task_id, action, action_space, frame_every=render.GIF_FRAME_EVERY, engine=self._engine)
        ball = None if rollout.ball is None or rollout.invalid_reason == "out_of_range" else (
            ball_body(rollout.scene, rollout.ball))
        frames = () if rollout.trace is None else rollout.trace.frames
        return Replay(outcome_of(rollout), rollout.scene, ball, frames)

    def render_gif(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> bytes:
        """The rollout as an animated GIF (the initial scene alone when the action is INVALID)."""
        replay = self.replay(task_id, action, action_space)
        return render.gif(replay.scene, replay.action_body, replay.frames)

    def prompt(self, task_id: str, tool: str | None = None) -> str:
        """The appendix PHYRE prompt; `<image>` marks where the scene image goes."""
        load_scene(task_id)  # unknown ids raise UnknownTaskError
        return resources.files("sim").joinpath("data/phyre/prompt.txt").read_text()


_ = outcome_of  # re-exported through rollout for callers that hold a Rollout
