"""CRAFT as an `sim.registry.Environment`: a task is one question about one video's scene.

Task ids are "<video_index>:<question_index>" (a bare "<video_index>" names the video's scene). The
scenes and questions are the dev set in CRAFT's formats (scenes.jsonl, questions.jsonl) in the
reference folder (`sim.craft.reference`). There is no action: `simulate` replays the scene itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

from sim import render
from sim.errors import SimError
from sim.events import scene_objects
from sim.outcome import Outcome
from sim.replay import Replay
from sim.scene import Scene
from sim.craft.reference import read_jsonl, reference_dir, reference_file
from sim.craft.scene import frame_of_poses, scene_from_state
from sim.craft.simulate import STEP_COUNT, simulate_frames

ACTION_SPACES = ("none",)
SPLITS = ("dev",)
GIF_FRAME_EVERY = 6  # 0.1 s of simulation a GIF frame


class UnknownCraftTaskError(SimError):
    """No such CRAFT task (video or question)."""

    field = "task_id"


class CraftEnvironment:
    """CRAFT's videos and questions; `folder` holds scenes.jsonl and questions.jsonl (default: the
    reference folder, read when first needed)."""

    name = "craft"
    action_spaces = ACTION_SPACES

    def __init__(self, folder: Path | None = None) -> None:
        self._folder = folder

    @property
    def folder(self) -> Path:
        """Where the scenes and questions are read from."""
        return self._folder if self._folder is not None else reference_dir()

    @cached_property
    def _scenes(self) -> dict[int, Mapping[str, Any]]:
        return {int(line["video_index"]): line for line in read_jsonl(reference_file("scenes.jsonl", self.folder))}

    @cached_property
    def _questions(self) -> dict[str, Mapping[str, Any]]:
        lines = read_jsonl(reference_file("questions.jsonl", self.folder))
        return {f"{q['video_index']}:{q['question_index']}": q for q in lines}

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """Every question of the dev set, as "<video_index>:<question_index>"."""
        if split not in (None, *SPLITS):
            raise UnknownCraftTaskError(f"unknown split {split!r}; known: {', '.join(SPLITS)}", field="split")
        return tuple(self._questions)

    def splits(self) -> tuple[str, ...]:
        """Split names: dev."""
        return SPLITS

    def question(self, task_id: str) -> Mapping[str, Any]:
        """The question record of a task (CRAFT's questions.jsonl line)."""
        try:
            return self._questions[task_id]
        except (KeyError, TypeError):
            raise UnknownCraftTaskError(f"unknown CRAFT question {task_id!r}") from None

    def scene_line(self, task_id: str) -> Mapping[str, Any]:
        """The scenes.jsonl line (controller and step-0 scene spec) of the task's video."""
        video = str(task_id).split(":", 1)[0]
        try:
            return self._scenes[int(video)]
        except (KeyError, ValueError):
            raise UnknownCraftTaskError(f"unknown CRAFT video {video!r} (task {task_id!r})") from None

    def scene(self, task_id: str) -> Scene:
        """The initial scene of the task's video."""
        return scene_from_state(self.scene_line(task_id)["scene_spec"], task_id=str(task_id))

    def _check_action(self, action: Sequence[float] | None) -> None:
        if action:
            raise SimError("CRAFT tasks take no action: send an empty action", field="action")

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
                      frames=tuple(frame_of_poses(step, poses) for step, poses in frames))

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
        """The appendix CRAFT prompt with the task's question (the question engine's part)."""
        from sim.craft.questions import prompt as craft_prompt  # type: ignore[import-not-found]

        return craft_prompt.prompt_text(self.question(task_id)["question"])
