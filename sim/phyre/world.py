"""PHYRE's world on Box2D (PyPI `box2d`, pybox2d 2.3.10): the Engine behind the PHYRE environment."""

from __future__ import annotations

import math

import Box2D
import numpy as np

from sim.engine import Collision, Frame, Motion, Trace
from sim.scene import Body, Circle, Scene

PIXELS_IN_METER = np.float32(6.0)  # `src/simulator/thrift_box2d_conversion.h:22`
GRAVITY = -9.8  # m/s^2, `thrift_box2d_conversion.cpp:28`
DENSITY = 0.25  # dynamic fixtures only, `thrift_box2d_conversion.cpp:29, 52-57`
FRICTION = 0.5  # `thrift_box2d_conversion.cpp:35`
RESTITUTION = 0.2  # `thrift_box2d_conversion.cpp:37`
ANGULAR_DAMPING = 0.01  # `thrift_box2d_conversion.cpp:45`
TIME_STEP = 1.0 / 60  # kFps = 60, `src/simulator/task_utils.h:25`
VELOCITY_ITERATIONS = 15  # `task_utils.h:26`
POSITION_ITERATIONS = 20  # `task_utils.h:27`
STEPS_FOR_SOLUTION = 3 * 60  # kStepsForSolution, `task_utils.h:33`
BALL_TOUCHING_THRESHOLD = 0.1 / 6.0  # metres, `src/simulator/task_validation.cpp:25`
# How often to look whether every dynamic body sleeps: once they all do nothing can change, so
# the rest of the rollout is known without stepping it. Any value gives the same outcome.
SLEEP_CHECK_EVERY = 16
# The chain event is the goal body's first change of motion once the action body has touched
# something: a step whose velocity change departs from the previous step's by more than this
# (m/s; free fall and rest both keep it constant) or whose spin change does (rad/s).
CHAIN_JERK = 0.5
CHAIN_SPIN_JERK = 0.5


def _p2m(value: float) -> float:
    # PHYRE's p2m(float pixels): the double is cast to float32, then divided by 6.0f.
    return float(np.float32(value) / PIXELS_IN_METER)


def _add_body(world: Box2D.b2World, body: Body) -> Box2D.b2Body:
    b2body = world.CreateBody(
        Box2D.b2BodyDef(
            type=Box2D.b2_dynamicBody if body.dynamic else Box2D.b2_staticBody,
            position=(_p2m(body.position[0]), _p2m(body.position[1])),
            angle=body.angle,
            angularDamping=ANGULAR_DAMPING,
            linearDamping=0.0,
        )
    )
    b2body.userData = body.index
    for shape in body.shapes:
        if isinstance(shape, Circle):
            b2shape = Box2D.b2CircleShape(radius=_p2m(shape.radius))
        else:
            b2shape = Box2D.b2PolygonShape(vertices=[(_p2m(x), _p2m(y)) for x, y in shape.vertices])
        b2body.CreateFixture(
            Box2D.b2FixtureDef(
                shape=b2shape,
                density=DENSITY if body.dynamic else 0.0,
                friction=FRICTION,
                restitution=RESTITUTION,
            )
        )
    return b2body


class _Contacts(Box2D.b2ContactListener):
    """Counts touching contacts of the goal pair and notes the action body's touches.

    Box2D calls BeginContact/EndContact exactly when a contact's IsTouching() flips, so touching is
    known without walking contact lists after every step, and Python runs only on those flips.
    """

    def __init__(self, goal: tuple[int, int], action_index: int, walls: frozenset[int]) -> None:
        super().__init__()
        self.goal = goal
        self.action_index = action_index
        self.walls = walls
        self.goal_touching = 0
        self.action_touching: dict[int, int] = {}
        self.action_changed = False
        # (other index, point, other's velocity and spin before, action body's velocity before)
        self.hit: tuple[int, tuple[float, float], tuple[float, float], float, tuple[float, float]] | None = None

    def BeginContact(self, contact: Box2D.b2Contact) -> None:  # noqa: N802 (Box2D's name)
        a, b = contact.fixtureA.body, contact.fixtureB.body
        ia, ib = a.userData, b.userData
        if (ia, ib) == self.goal or (ib, ia) == self.goal:
            self.goal_touching += 1
        if self.action_index in (ia, ib):
            other, ball = (b, a) if ia == self.action_index else (a, b)
            index = other.userData
            self.action_touching[index] = self.action_touching.get(index, 0) + 1
            self.action_changed = True
            if self.hit is None and index not in self.walls:
                # Called before the step's velocity solve: these are the velocities before impact.
                point = _contact_point(contact, tuple(ball.position))
                self.hit = (index, point, tuple(other.linearVelocity), other.angularVelocity,
                            tuple(ball.linearVelocity))

    def EndContact(self, contact: Box2D.b2Contact) -> None:  # noqa: N802
        ia, ib = contact.fixtureA.body.userData, contact.fixtureB.body.userData
        if (ia, ib) == self.goal or (ib, ia) == self.goal:
            self.goal_touching -= 1
        if self.action_index in (ia, ib):
            self.action_touching[ib if ia == self.action_index else ia] -= 1
            self.action_changed = True


def _contact_point(contact: Box2D.b2Contact, fallback: tuple[float, float]) -> tuple[float, float]:
    points = contact.worldManifold.points[: contact.manifold.pointCount]
    if not points:
        return fallback
    return sum(p[0] for p in points) / len(points), sum(p[1] for p in points) / len(points)


def _pixels(v: tuple[float, float]) -> tuple[float, float]:
    return float(v[0]) * 6.0, float(v[1]) * 6.0


class Box2DEngine:
    """PHYRE's simulation semantics on pybox2d (see PHYRE.md): the `sim.engine.Engine` for PHYRE.

    Units in and out are scene pixels (y up); Box2D works in metres internally.
    """

    def rollout(
        self, scene: Scene, action_body: Body | None, max_steps: int, frame_every: int = 0
    ) -> Trace:
        """Simulate until solved (goal held 180 consecutive steps), asleep, or `max_steps`."""
        world = Box2D.b2World(gravity=(0.0, GRAVITY), doSleep=True)
        bodies = [_add_body(world, body) for body in scene.bodies]
        ball = _add_body(world, action_body) if action_body is not None else None
        if ball is not None:
            ball.userData = len(scene.bodies)
            bodies.append(ball)
        walls = frozenset(b.index for b in scene.bodies if b.is_wall)
        listener = _Contacts((scene.goal.body1, scene.goal.body2), len(scene.bodies) if ball else -1, walls)
        world.contactListener = listener
        dynamic = [b for b in bodies if b.type == Box2D.b2_dynamicBody]
        two_balls = _two_ball_radius(scene)
        body1, body2 = bodies[scene.goal.body1], bodies[scene.goal.body2]

        frames: list[Frame] = []
        solved_count = 0
        solved = False
        holds = False
        first_contact: tuple[int, ...] = ()
        first_contact_step: int | None = None
        first_collision: Collision | None = None
        chain: Motion | None = None
        last_v, last_w, last_dv, last_dw = (0.0, 0.0), 0.0, (0.0, 0.0), 0.0
        step = 0
        while step < max_steps:
            world.Step(TIME_STEP, VELOCITY_ITERATIONS, POSITION_ITERATIONS)
            if listener.action_changed:
                listener.action_changed = False
                if first_contact_step is None:
                    touched = tuple(sorted(i for i, n in listener.action_touching.items() if n > 0))
                    if touched:
                        first_contact, first_contact_step = touched, step
            if first_collision is None and listener.hit is not None:
                first_collision = _collision(step, listener.hit, bodies[listener.hit[0]], ball)
            if chain is None:
                v, w = body1.linearVelocity, body1.angularVelocity
                dv, dw = (v[0] - last_v[0], v[1] - last_v[1]), w - last_w
                if first_contact_step is not None and (
                    math.hypot(dv[0] - last_dv[0], dv[1] - last_dv[1]) > CHAIN_JERK
                    or abs(dw - last_dw) > CHAIN_SPIN_JERK
                ):
                    chain = Motion(step=step, position=_pixels(body1.position), velocity=_pixels(v), spin=float(w))
                last_v, last_w, last_dv, last_dw = (v[0], v[1]), w, dv, dw
            if two_balls is not None:
                p, q = body1.position, body2.position
                holds = math.hypot(p[0] - q[0], p[1] - q[1]) < two_balls
            else:
                holds = listener.goal_touching > 0
            if holds:
                solved_count += 1
                if solved_count >= STEPS_FOR_SOLUTION:
                    solved = True
                    break
            else:
                solved_count = 0
            if frame_every and step % frame_every == 0:
                frames.append(_frame(step, bodies))
            if step % SLEEP_CHECK_EVERY == 0 and not any(b.awake for b in dynamic):
                # Frozen from here on: every later step repeats this one's goal state.
                remaining = STEPS_FOR_SOLUTION - solved_count
                if holds and step + remaining < max_steps:
                    step, solved = step + remaining, True
                else:
                    step = max_steps
                break
            step += 1
        if frame_every:
            frames.append(_frame(min(step, max_steps - 1), bodies))
        world.contactListener = None
        return Trace(
            steps=step,
            solved=solved,
            first_contact=first_contact,
            first_contact_step=first_contact_step,
            first_collision=first_collision,
            chain=chain,
            frames=tuple(frames),
        )


def _two_ball_radius(scene: Scene) -> float | None:
    # Ball-ball special case (`task_validation.cpp:332-342, 380-387`): touching is centre distance
    # < r1 + r2 + 0.1 px when both goal bodies are single circles.
    b1, b2 = scene.bodies[scene.goal.body1], scene.bodies[scene.goal.body2]
    if len(b1.shapes) == 1 == len(b2.shapes) and isinstance(b1.shapes[0], Circle) and isinstance(b2.shapes[0], Circle):
        return _p2m(b1.shapes[0].radius) + _p2m(b2.shapes[0].radius) + BALL_TOUCHING_THRESHOLD
    return None


def _collision(step: int, hit: tuple, other: Box2D.b2Body, ball: Box2D.b2Body) -> Collision:
    index, point, v_before, w_before, ball_before = hit
    if other.type == Box2D.b2_dynamicBody:
        v_after, w_after = tuple(other.linearVelocity), other.angularVelocity
    else:  # a static body does not move: report the action body's own rebound
        v_before, v_after, w_before, w_after = ball_before, tuple(ball.linearVelocity), 0.0, 0.0
    return Collision(
        step=step,
        body=index,
        point=_pixels(point),
        velocity_change=_pixels((v_after[0] - v_before[0], v_after[1] - v_before[1])),
        spin_change=float(w_after - w_before),
        incoming=_pixels(ball_before),
    )


def _frame(step: int, bodies: list[Box2D.b2Body]) -> Frame:
    return Frame(step=step, poses=tuple((*_pixels(b.position), float(b.angle)) for b in bodies))
