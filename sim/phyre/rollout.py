"""One PHYRE action, end to end: map it, check it, simulate it, extract its Outcome."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sim.coords import ImageFrame
from sim.engine import Engine, Trace, rollouts
from sim.events import build_outcome
from sim.outcome import Action, Outcome
from sim.phyre.actions import OCCLUDES_BODY, Ball, map_action, occluded_body
from sim.phyre.tasks import load_scene
from sim.scene import Body, Circle, Color, Scene, ShapeType

MAX_STEPS = 1000  # kMaxSteps, `src/simulator/task_utils.h:35`
ENGINES = ("native", "pybox2d")


def default_engine_name() -> str:
    """The engine used when none is named: "native" when the native core is installed, else "pybox2d"."""
    try:
        import phyre_native  # noqa: F401
    except ImportError:
        return "pybox2d"
    return "native"


def make_engine(name: str | None = None) -> Engine:
    """"native" (PHYRE's own Box2D in C++, the default when installed) or "pybox2d" (the reference
    re-creation on PyPI `box2d`, the fallback)."""
    name = name or default_engine_name()
    if name == "native":
        from sim.phyre.native import NativeEngine

        return NativeEngine()
    if name == "pybox2d":
        from sim.phyre.world import Box2DEngine

        return Box2DEngine()
    raise ValueError(f"unknown PHYRE engine {name!r}: expected one of {ENGINES}")


# The default of `run` (the native core when installed); `PhyreEnvironment(engine=...)` picks another.
ENGINE: Engine = make_engine()


@dataclass(frozen=True, slots=True)
class Rollout:
    """A rollout's raw parts: the ball (None when unmappable), why it is INVALID, and the trace."""

    scene: Scene
    ball: Ball | None
    invalid_reason: str | None
    trace: Trace | None


def ball_body(scene: Scene, ball: Ball) -> Body:
    """The user ball as a scene body: RED BALL, diameter 2r (`src/simulator/creator.cpp:52-67`)."""
    return Body(
        index=len(scene.bodies), color=Color.RED, shape_type=ShapeType.BALL, dynamic=True,
        shapes=(Circle(radius=float(ball.r)),), position=(float(ball.x), float(ball.y)), angle=0.0,
        diameter=2.0 * ball.r,
    )


def run(
    task_id: str, action: Sequence[float], action_space: str, frame_every: int = 0, engine: Engine | None = None
) -> Rollout:
    """Map, validate and simulate one action (INVALID ones are not simulated) on `engine` (default `ENGINE`)."""
    scene = load_scene(task_id)
    mapped = map_action(action, action_space)
    if mapped.invalid_reason is not None:
        return Rollout(scene, mapped.ball, mapped.invalid_reason, None)
    assert mapped.ball is not None
    if occluded_body(scene, mapped.ball) is not None:
        return Rollout(scene, mapped.ball, OCCLUDES_BODY, None)
    trace = (engine or ENGINE).rollout(scene, ball_body(scene, mapped.ball), MAX_STEPS, frame_every)
    return Rollout(scene, mapped.ball, None, trace)


def run_many(task_id: str, actions: Sequence[Sequence[float]], action_space: str) -> list[Rollout]:
    """`run` for many actions of one task; the valid ones go to the engine in one call."""
    scene = load_scene(task_id)
    out: list[Rollout | None] = []
    valid: list[tuple[int, Ball]] = []
    for action in actions:
        mapped = map_action(action, action_space)
        if mapped.invalid_reason is not None:
            out.append(Rollout(scene, mapped.ball, mapped.invalid_reason, None))
            continue
        assert mapped.ball is not None
        if occluded_body(scene, mapped.ball) is not None:
            out.append(Rollout(scene, mapped.ball, OCCLUDES_BODY, None))
            continue
        valid.append((len(out), mapped.ball))
        out.append(None)
    traces = rollouts(ENGINE, scene, [ball_body(scene, ball) for _, ball in valid], MAX_STEPS)
    for (i, ball), trace in zip(valid, traces, strict=True):
        out[i] = Rollout(scene, ball, None, trace)
    return out  # type: ignore[return-value]


def outcome_of(rollout: Rollout) -> Outcome:
    """The Outcome of a rollout, in image pixels."""
    action = None
    if rollout.ball is not None:
        x, y = ImageFrame(rollout.scene.width, rollout.scene.height).to_image(rollout.ball.x, rollout.ball.y)
        action = Action(x=x, y=y, r=float(rollout.ball.r))
    return build_outcome(rollout.scene, action, rollout.trace, rollout.invalid_reason)


def simulate(
    task_id: str, action: Sequence[float], action_space: str = "normalized", engine: Engine | None = None
) -> Outcome:
    """Run one action and return its Outcome."""
    return outcome_of(run(task_id, action, action_space, engine=engine))


def simulate_many(
    task_id: str, actions: Sequence[Sequence[float]], action_space: str = "normalized"
) -> list[Outcome]:
    """Run many actions of one task (one call into the engine) and return their Outcomes."""
    return [outcome_of(r) for r in run_many(task_id, actions, action_space)]
