"""PHYRE's world on the native core (package `vaora-phyre-native`): Box2D 2.3.2 from PyPI.

The core (native/src/phyre_core.cpp) builds PHYRE's world from the scene's arrays, steps it with
PHYRE's settings, applies PHYRE's goal and 180-step rule, and returns plain arrays; this module
turns them into Traces. One call runs many actions of one task.
"""

from __future__ import annotations

from collections.abc import Sequence

import phyre_native

from sim.engine import Collision, Frame, Motion, Trace
from sim.scene import Body, Circle, Scene

# Integer and float columns of the core's results (native/src/phyre_core.cpp, IntColumn/FloatColumn).
STEPS, SOLVED, CONTACT_STEP, COLLISION_STEP, COLLISION_BODY, CHAIN_STEP, STEPPED = range(7)
POINT, DV, DW, INCOMING = (0, 1), (2, 3), 4, (5, 6)
CHAIN_POSITION, CHAIN_VELOCITY, CHAIN_SPIN = (7, 8), (9, 10), 11
# How often the core looks whether every dynamic body sleeps (any period gives the same outcome).
SLEEP_CHECK_EVERY = 1
# Stop once the goal can no longer be reached in time and every event of the trace is known.
STOP_WHEN_DECIDED = True


def _task(scene: Scene) -> phyre_native.Task:
    dynamic, poses, wall = [], [], []
    shape_body, shape_radius, shape_vertex_count, vertices = [], [], [], []
    for body in scene.bodies:
        dynamic.append(int(body.dynamic))
        poses += [body.position[0], body.position[1], body.angle]
        wall.append(int(body.is_wall))
        for shape in body.shapes:
            shape_body.append(body.index)
            if isinstance(shape, Circle):
                shape_radius.append(shape.radius)
                shape_vertex_count.append(0)
            else:
                shape_radius.append(-1.0)
                shape_vertex_count.append(len(shape.vertices))
                vertices += [c for vertex in shape.vertices for c in vertex]
    return phyre_native.Task(dynamic, poses, shape_body, shape_radius, shape_vertex_count, vertices, wall,
                             scene.goal.body1, scene.goal.body2)


# One native task per scene, built once per process and reused by all its rollouts.
_TASKS: dict[tuple[str, str], phyre_native.Task] = {}


def _cached_task(scene: Scene) -> phyre_native.Task:
    key = (scene.env, scene.task_id)
    task = _TASKS.get(key)
    if task is None:
        task = _TASKS[key] = _task(scene)
    return task


def _ball(body: Body) -> tuple[float, float, float]:
    shape = body.shapes[0] if len(body.shapes) == 1 else None
    if not isinstance(shape, Circle) or not body.dynamic or body.angle != 0.0:
        raise ValueError("the native PHYRE core takes a dynamic ball as the action body")
    return body.position[0], body.position[1], shape.radius


def _pixels(x: float, y: float) -> tuple[float, float]:
    return x * 6.0, y * 6.0


def _trace(ints: Sequence[int], floats: Sequence[float], touched: Sequence[int], frames: Sequence[float],
           bodies: int) -> Trace:
    collision = chain = None
    if ints[COLLISION_STEP] >= 0:
        collision = Collision(
            step=ints[COLLISION_STEP], body=ints[COLLISION_BODY], point=_pixels(*(floats[i] for i in POINT)),
            velocity_change=_pixels(*(floats[i] for i in DV)), spin_change=floats[DW],
            incoming=_pixels(*(floats[i] for i in INCOMING)),
        )
    if ints[CHAIN_STEP] >= 0:
        chain = Motion(
            step=ints[CHAIN_STEP], position=_pixels(*(floats[i] for i in CHAIN_POSITION)),
            velocity=_pixels(*(floats[i] for i in CHAIN_VELOCITY)), spin=floats[CHAIN_SPIN],
        )
    width = 1 + 3 * bodies
    return Trace(
        steps=ints[STEPS],
        solved=bool(ints[SOLVED]),
        first_contact=tuple(i for i, hit in enumerate(touched) if hit),
        first_contact_step=ints[CONTACT_STEP] if ints[CONTACT_STEP] >= 0 else None,
        first_collision=collision,
        chain=chain,
        frames=tuple(
            Frame(step=int(frames[k]), poses=tuple(
                (*_pixels(frames[j], frames[j + 1]), frames[j + 2]) for j in range(k + 1, k + width, 3)))
            for k in range(0, len(frames), width)
        ),
    )


class NativeEngine:
    """PHYRE's simulation semantics on the native core: the `sim.engine.Engine` for PHYRE.

    Units in and out are scene pixels (y up); Box2D works in metres internally. The action body
    must be PHYRE's user ball (one circle, dynamic, angle 0).
    """

    def rollout(
        self, scene: Scene, action_body: Body | None, max_steps: int, frame_every: int = 0
    ) -> Trace:
        """Simulate until solved (goal held 180 consecutive steps), asleep, or `max_steps`."""
        if action_body is None:
            raise ValueError("the native PHYRE core needs an action body")
        return self.rollouts(scene, [action_body], max_steps, frame_every)[0]

    def rollouts(
        self, scene: Scene, action_bodies: Sequence[Body], max_steps: int, frame_every: int = 0
    ) -> list[Trace]:
        """`rollout` for many action bodies on one scene, in one call into the core."""
        task = _cached_task(scene)
        n = len(scene.bodies)
        balls = [c for body in action_bodies for c in _ball(body)]
        ints, floats, touched, frames = task.rollouts(
            balls, max_steps, frame_every, SLEEP_CHECK_EVERY, STOP_WHEN_DECIDED)
        ni, nf = phyre_native.INT_COLUMNS, phyre_native.FLOAT_COLUMNS
        return [
            _trace(ints[i * ni:(i + 1) * ni], floats[i * nf:(i + 1) * nf], touched[i * n:(i + 1) * n],
                   frames[i] if frame_every else (), n + 1)
            for i in range(len(action_bodies))
        ]
