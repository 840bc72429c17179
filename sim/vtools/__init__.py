"""Virtual Tools (Allen, Smith & Tenenbaum 2020; docs/vtools.md): levels, tools, rollouts, pictures, prompt.

Rollouts run on the original game's chipmunk-js engine under Node.js by default, or on a pymunk 7 port.
"""

from __future__ import annotations

from collections.abc import Sequence

from sim import render
from sim.outcome import Outcome
from sim.replay import Replay
from sim.scene import Scene
from sim.vtools.levels import SPLITS, TOOL_NAMES, level, task_ids
from sim.vtools.prompt import describe_tool, prompt_text
from sim.vtools.rollout import ACTION_SPACES, ENGINES, make_engine, outcome_of, read_action, run, simulate
from sim.vtools.scenes import scene as level_scene
from sim.vtools.tools import tool_body

GIF_FRAME_EVERY = 2  # one GIF frame per 0.2 s of game clock (50 ms each: 4x speed)

__all__ = ["ENGINES", "TOOL_NAMES", "VToolsEnvironment", "simulate"]


class VToolsEnvironment:
    """The Virtual Tools game as an `sim.registry.Environment` (task ids are level names).

    `engine` picks the physics: "chipmunk-js" (default: the original game's chipmunk-js 6.1.2 under
    node, 100% status agreement and 100% of successes on the 5,763 dev placements, ~35-55 rollouts/s;
    needs `node`) or "pymunk" (pymunk 7, ~150 full rollouts/s per core, 95.9% agreement, 90.0% of
    the successes: Chipmunk 7 orders contact points the other way round, see world.py).
    Faithful first: the default is the original engine. See benchmarks/fidelity_vtools.py and
    speed_vtools.py.
    """

    name = "vtools"
    action_spaces = ACTION_SPACES

    def __init__(self, engine: str = "chipmunk-js") -> None:
        self.engine_name = engine
        self._engine = make_engine(engine)

    def task_ids(self, split: str | None = None) -> tuple[str, ...]:
        """The 18 Original levels (None or "original"), or the 10 "validation" levels."""
        return task_ids(split)

    def splits(self) -> tuple[str, ...]:
        """Split names: original, validation."""
        return SPLITS

    def scene(self, task_id: str) -> Scene:
        """The initial scene, with the paper's colour remap."""
        return level_scene(task_id)

    def simulate(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> Outcome:
        """Place `tool` (obj1, obj2, obj3; default obj1) at `action` and run the level for 20 s."""
        return simulate(task_id, action, action_space, tool, engine=self._engine)

    def render_png(
        self, task_id: str, action: Sequence[float] | None = None, action_space: str | None = None,
        tool: str | None = None,
    ) -> bytes:
        """The initial scene as a 256x256 PNG (remapped colours, dark-grey block zones), tool if given."""
        scene = level_scene(task_id)
        if action is None:
            return render.png(scene)
        placed = read_action(scene, action, action_space or "world", tool)
        return render.png(scene, tool_body(scene, task_id, placed.tool, placed.x, placed.y))

    def replay(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> Replay:
        """Run one placement keeping frames every `GIF_FRAME_EVERY` steps."""
        rollout = run(task_id, action, action_space, tool, frame_every=GIF_FRAME_EVERY, engine=self._engine)
        frames = () if rollout.trace is None else rollout.trace.frames
        return Replay(outcome_of(rollout), rollout.scene, rollout.body, frames)

    def render_gif(
        self, task_id: str, action: Sequence[float], action_space: str, tool: str | None = None
    ) -> bytes:
        """The rollout as an animated GIF (the initial scene with the tool when it is INVALID)."""
        replay = self.replay(task_id, action, action_space, tool)
        return render.gif(replay.scene, replay.action_body, replay.frames)

    def tools(self, task_id: str) -> dict[str, str]:
        """The level's tools, in order, each with its shape as the prompt describes it (the first is the
        default of every route that takes a `tool`)."""
        lv = level(task_id)
        return {name: describe_tool(lv.tools[name]) for name in TOOL_NAMES}

    def prompt(self, task_id: str, tool: str | None = None) -> str:
        """The appendix Virtual-Tool prompt with `<RED_OBJECT_SHAPE>` filled in for `tool`."""
        return prompt_text(level(task_id), tool)
