"""CRAFT as an `sim.registry.Environment`: a task is one question about one video's scene.

Task ids are "<video_index>:<question_index>"; the question sets (the shipped evaluation set, or
the dev set in the reference folder) are `sim.craft.questions.tasks.CraftTasks`. This module adds
the physics and the pictures. There is no action: `simulate` replays the video itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

from sim import render
from sim.errors import BadActionError, UnknownSplitError, UnknownTaskError
from sim.events import scene_objects
from sim.outcome import Outcome
from sim.replay import Replay
from sim.scene import Scene
from sim.craft.reference import reference_dir
from sim.craft.scene import frame_of_poses, scene_from_state
from sim.craft.simulate import STEP_COUNT, simulate_frames

ACTION_SPACES = ("none",)
GIF_FRAME_EVERY = 6  # 0.1 s of simulation a GIF frame


class UnknownCraftTaskError(UnknownTaskError):
    """No such CRAFT task."""


class CraftEnvironment:
    """CRAFT's questions and videos. `folder` holds questions.jsonl and scenes.jsonl (gzipped or not);
    default: the shipped evaluation set, else the dev set in the reference folder."""

    name = "craft"
    action_spaces = ACTION_SPACES

    def __init__(self, folder: Path | None = None) -> None:
        self._folder = folder

    @cached_property
    def tasks(self) -> Any:
        """The question set (`CraftTasks`), read once."""
        from sim.craft.questions.tasks import CraftTasks, shipped_dir

        folder = self._folder
        if folder is None:
            shipped = shipped_dir()
            folder = shipped if any(shipped.glob("questions.jsonl*")) else reference_dir()
        return CraftTasks(folder)

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """Every question, or those of one category."""
        try:
            return self.tasks.task_ids(split)
        except ValueError as exc:
            raise UnknownSplitError(str(exc)) from None

    def splits(self) -> tuple[str, ...]:
        """The categories: descriptive, counterfactual, enable, cause, prevent."""
        return self.tasks.splits()

    def scene_line(self, task_id: str) -> Mapping[str, Any]:
        """The scenes.jsonl line (controller, step-0 scene spec) of the task's video."""
        try:
            return self.tasks.scene_line(task_id)
        except (KeyError, TypeError) as exc:
            raise UnknownCraftTaskError(str(exc.args[0]) if exc.args else f"unknown task {task_id!r}") from None

    def task_info(self, task_id: str) -> dict[str, Any]:
        """The question, its category, template, true answer and the served prompt (for /tasks/craft/{id})."""
        try:
            return self.tasks.info(task_id)
        except KeyError as exc:
            raise UnknownCraftTaskError(str(exc.args[0]) if exc.args else f"unknown task {task_id!r}") from None

    def scene(self, task_id: str) -> Scene:
        """The initial scene of the task's video."""
        return scene_from_state(self.scene_line(task_id)["scene_spec"], task_id=str(task_id))

    def _check_action(self, action: Sequence[float] | None) -> None:
        if action:
            raise BadActionError("CRAFT tasks take no action: send an empty action")

    def replay(self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
               tool: str | None = None) -> Replay:
        """The video's own rollout (10 s), with a frame every 0.1 s."""
        self._check_action(action)
        scene = self.scene(task_id)
        line = self.scene_line(task_id)
        steps = int((line.get("controller") or {}).get("stepCount", STEP_COUNT))
        _, frames = simulate_frames(line["scene_spec"], GIF_FRAME_EVERY, steps)
        outcome = Outcome(env=self.name, objects=scene_objects(scene), task_id=str(task_id), steps=steps)
        return Replay(outcome=outcome, scene=scene, action_body=None,
                      frames=tuple(frame_of_poses(scene, step, poses) for step, poses in frames))

    def simulate(self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
                 tool: str | None = None) -> Outcome:
        """The video's Outcome: its objects (no action, no status); events live in the CRAFT record."""
        return self.replay(task_id, action, action_space, tool).outcome

    def render_png(self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
                   tool: str | None = None) -> bytes:
        """The initial scene as a 256x256 PNG."""
        self._check_action(action)
        return render.png(self.scene(task_id))

    def render_gif(self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
                   tool: str | None = None) -> bytes:
        """The video's rollout as an animated GIF."""
        rep = self.replay(task_id, action, action_space, tool)
        return render.gif(rep.scene, None, rep.frames)

    def prompt(self, task_id: str, tool: str | None = None) -> str:
        """The appendix CRAFT prompt with the task's question."""
        try:
            return self.tasks.prompt(task_id)
        except KeyError as exc:
            raise UnknownCraftTaskError(str(exc.args[0]) if exc.args else f"unknown task {task_id!r}") from None
