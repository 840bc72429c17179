"""The pymunk 7 engine behind the seam: PhysicsGaming's world and goal rules (main.js, cp.js 6.1.2)."""

from __future__ import annotations

import math

import pymunk
from pymunk._chipmunk_cffi import lib as _cp

from sim.engine import Collision, Frame, Motion, Trace
from sim.scene import Body, Circle, Scene
from sim.vtools.geometry import Poly, compound_frame
from sim.vtools.scenes import BodyPhysics, GoalRule

STEP_TIME = 0.1  # toolpicker_js.py ToolPicker(basicTimestep=0.1): one game step
SUB_DT = 0.01  # every level's world.bts (ToolPicker worldTimestep=0.01)
SUBSTEPS = 11  # main.js:1459 PGWorld.step: floor(0.1/0.01) = 10, plus remtime = bts % t = 0.01
MAX_TIME = 20.0  # js_contexts.py:39 runGW stops once t >= maxtime (ToolPicker maxTime=20)
ITERATIONS = 10  # cp.js:3623 Space: iterations = 10
COLLISION_SLOP = 0.1  # cp.js:3647 collisionSlop
COLLISION_BIAS = (1 - 0.1) ** 60  # cp.js:3652 collisionBias = pow(1 - 0.1, 60)
COLLISION_PERSISTENCE = 3  # cp.js:3656 collisionPersistence
SLEEP_TIME = math.inf  # cp.js:3641 sleepTimeThreshold = Infinity: no sleeping in PhysicsGaming
TOOL_DENSITY = 1.0  # js_contexts.py:320 addTool: density 1
# The chain event is the goal body's first change of motion once the action body has touched
# something (as sim/phyre/world.py): sampled after every 0.1 s step, a velocity change departing
# from the previous step's by more than CHAIN_JERK px/s (free fall, 22 px/s per step, and rest both
# keep it constant), or a spin change departing by more than CHAIN_SPIN_JERK rad/s.
CHAIN_JERK = 5.0
CHAIN_SPIN_JERK = 0.5
# Chipmunk 7 clips contact edges in counter-clockwise order where Chipmunk-JS 6.1 lists penetrating
# vertices in clockwise order, and the sequential solver's result depends on that order (a flat
# landing gets a sideways kick of opposite sign). Simulating the mirrored world (x -> width - x)
# flips Chipmunk 7's order; on the dev set it moved agreement 0.9589 -> 0.9559 and successes
# 0.9005 -> 0.9092, better on SeeSaw/Basic/Unbox, worse on Gap/Shafts/Falling: kept off.
MIRROR = False

CT_SOLID, CT_GOAL_OBJECT, CT_REGION, CT_ACTION = 1, 2, 3, 4


def max_steps() -> int:
    """Game steps of a full rollout: runGW adds 0.1 to t until t >= 20 in doubles (200)."""
    t, n = 0.0, 0
    while t < MAX_TIME:
        t += STEP_TIME
        n += 1
    return n


class _Rule:
    """main.js `PGCond_SpecificInGoal`, `PGCond_ManyInGoal`, `PGCond_SpecificTouch` timers."""

    __slots__ = ("kind", "duration", "region_shape", "time", "tin", "inside")

    def __init__(self, rule: GoalRule, region_shape: pymunk.Shape | None) -> None:
        self.kind = rule.kind
        self.duration = rule.duration
        self.region_shape = region_shape
        self.time = 0.0
        self.tin = 0.0
        self.inside: list[pymunk.Shape] = []

    def begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        shape = arbiter.shapes[0]
        if self.kind == "many":
            if shape not in self.inside:
                self.inside.append(shape)
                if len(self.inside) == 1:
                    self.tin = self.time
        else:
            self.tin = self.time
        if self.kind != "touch":
            arbiter.process_collision = False  # main.js sgbeg returns false

    def separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        shape = arbiter.shapes[0]
        if shape.body is None:  # the space is being freed after the rollout
            return
        if self.kind == "many":
            if shape in self.inside:
                self.inside.remove(shape)
                if not self.inside:
                    self.tin = 0.0
        elif self.kind == "touch":
            self.tin = 0.0
        elif self.region_shape is not None:
            # main.js:1172: reset unless the centre is strictly inside (cp.js Shape.pointQuery: d < 0).
            if self.region_shape.point_query(shape.body.position).distance >= 0:
                self.tin = 0.0

    def won(self) -> bool:
        # main.js:1192 remainingTime: max(dur - (time - tin), 0) === 0, with tin === 0 as "out".
        return self.tin != 0 and max(self.duration - (self.time - self.tin), 0) == 0


class _Contacts:
    """The action body's first touches: which bodies, and the first non-wall one in detail."""

    __slots__ = ("flip", "index_of", "walls", "action", "step", "first", "first_step", "pending", "hit")

    def __init__(self, index_of: dict[pymunk.Shape, int], walls: set[int], action: pymunk.Body,
                 flip: _Flip) -> None:
        self.flip = flip
        self.index_of = index_of
        self.walls = walls
        self.action = action
        self.step = 0
        self.first: set[int] = set()
        self.first_step: int | None = None
        self.pending: tuple | None = None
        self.hit: Collision | None = None

    def begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        other = arbiter.shapes[1]
        if other.sensor:
            return
        index = self.index_of[other]
        if self.first_step is None or self.first_step == self.step:
            self.first_step = self.step
            self.first.add(index)
        if self.hit is None and self.pending is None and index not in self.walls:
            body = other.body
            target = body if body.body_type == pymunk.Body.DYNAMIC else self.action
            points = arbiter.contact_point_set.points
            point = tuple(points[0].point_a) if points else tuple(self.action.position)  # simulated frame
            self.pending = (index, point, target, tuple(target.velocity), target.angular_velocity,
                            tuple(self.action.velocity))

    def settle(self) -> None:
        index, point, target, v0, w0, incoming = self.pending
        v1 = target.velocity
        f = self.flip
        self.hit = Collision(
            step=self.step, body=index, point=f.point(point),
            velocity_change=f.vector((v1[0] - v0[0], v1[1] - v0[1])),
            spin_change=f.spin(target.angular_velocity - w0), incoming=f.vector(incoming),
        )
        self.pending = None


class _Flip:
    """World <-> simulated frame: the identity, or the mirror x -> width - x (see MIRROR)."""

    __slots__ = ("on", "width")

    def __init__(self, on: bool, width: float) -> None:
        self.on = on
        self.width = width

    def point(self, p: tuple[float, float]) -> tuple[float, float]:
        return (self.width - p[0], p[1]) if self.on else (p[0], p[1])

    def vector(self, v: tuple[float, float]) -> tuple[float, float]:
        return (-v[0], v[1]) if self.on else (v[0], v[1])

    def spin(self, w: float) -> float:
        return -w if self.on else w

    def local(self, verts: tuple[tuple[float, float], ...]) -> list[tuple[float, float]]:
        return [(-x, y) for x, y in verts] if self.on else list(verts)

    def world(self, verts: tuple[tuple[float, float], ...], offset: tuple[float, float]) -> list:
        return [self.point((x + offset[0], y + offset[1])) for x, y in verts]


def _space(gravity: float) -> pymunk.Space:
    space = pymunk.Space()
    space.gravity = (0.0, -gravity)
    space.iterations = ITERATIONS
    space.collision_slop = COLLISION_SLOP
    space.collision_bias = COLLISION_BIAS
    space.collision_persistence = COLLISION_PERSISTENCE
    space.sleep_time_threshold = SLEEP_TIME
    return space


class PymunkEngine:
    """Chipmunk 7 (pymunk 7) standing in for chipmunk-js 6.1.2; see the module constants.

    Everything PhysicsGaming sets is matched: bodies, masses and moments as main.js computes them,
    shape order, friction and elasticity (multiplied per pair by both engines), gravity, the
    11 sub-steps of 0.01 s per 0.1 s step, the goal timers on begin/separate of the goal sensor.
    Free flight is identical to the last bit; contacts are not: Chipmunk 6 puts contacts at the
    penetrating vertices (SAT) and lists them in clockwise vertex order, Chipmunk 7 clips edges
    (GJK/EPA) in counter-clockwise order, and the sequential-impulse result of an impact depends on
    that order. On the 5,763 dev placements this engine agrees with the original on 95.9% of
    statuses and reproduces 90.0% of its successes; the original engine with only the order of its
    poly-poly contacts reversed agrees with itself on 96.7% and keeps 93.5% (2,000 placements), so
    closing the gap needs chipmunk-js's own collision and solver order, not tuning. For that,
    `sim.vtools.jsworld.ChipmunkJsEngine` runs chipmunk-js itself (100% on the dev set, ~1/4 the speed).
    """

    def rollout(
        self, scene: Scene, action_body: Body | None, max_steps: int, frame_every: int = 0
    ) -> Trace:
        """Simulate one rollout (Engine Protocol). Steps are 0.1 s game steps of 11 sub-steps."""
        polys = None if action_body is None else tuple(tuple(v) for v in action_body.world_vertices())
        return self.rollout_polygons(scene, polys, max_steps, frame_every)

    def rollout_polygons(
        self, scene: Scene, polys: tuple[Poly, ...] | None, max_steps: int, frame_every: int = 0
    ) -> Trace:
        """Simulate one rollout with the tool given as world polygons, as addTool adds them."""
        physics: tuple[BodyPhysics, ...] = scene.extra["physics"]
        rule_spec: GoalRule = scene.extra["rule"]
        space = _space(scene.extra["gravity"])
        flip = _Flip(MIRROR, scene.width)
        static = space.static_body
        goal_objects = set(rule_spec.objects)
        index_of: dict[pymunk.Shape, int] = {}
        bodies: list[pymunk.Body | None] = []
        region_shape: pymunk.Shape | None = None
        for body, phys in zip(scene.bodies, physics, strict=True):
            if phys.kind == "Block":
                bodies.append(None)  # block zones only matter for placement (tools.py)
                continue
            if body.dynamic:
                pb = pymunk.Body(phys.mass, phys.moment)
                pb.position = flip.point(body.position)
                pb.angle = flip.spin(body.angle)
                space.add(pb)
                owner = pb
            else:
                pb, owner = None, static
            bodies.append(pb)
            ctype = CT_GOAL_OBJECT if body.index in goal_objects else CT_SOLID
            if rule_spec.kind == "touch" and body.index == rule_spec.region:
                ctype = CT_REGION
            for shape in body.shapes:
                if isinstance(shape, Circle):
                    centre = (0.0, 0.0) if body.dynamic else flip.point(body.position)
                    ps: pymunk.Shape = pymunk.Circle(owner, shape.radius, centre)
                else:
                    ps = pymunk.Poly(owner, _verts(flip, shape.vertices, body))
                ps.friction = phys.friction
                ps.elasticity = phys.elasticity
                ps.collision_type = ctype
                if body.sensor:
                    ps.sensor = True
                    if body.index == rule_spec.region:
                        ps.collision_type = CT_REGION
                        region_shape = ps
                    else:
                        continue
                index_of[ps] = body.index
                space.add(ps)
            if phys.sensor is not None and body.index == rule_spec.region:
                ps = pymunk.Poly(owner, _verts(flip, phys.sensor, body))
                ps.sensor = True
                ps.collision_type = CT_REGION
                region_shape = ps
                index_of[ps] = body.index
                space.add(ps)
        rule = _Rule(rule_spec, region_shape)
        space.on_collision(CT_GOAL_OBJECT, CT_REGION, begin=rule.begin, separate=rule.separate)
        contacts = None
        action = None
        if polys is not None:
            (gx, gy), mass, moment = compound_frame(polys, TOOL_DENSITY)
            action = pymunk.Body(mass, moment)
            action.position = flip.point((gx, gy))
            space.add(action)
            for poly in polys:
                ps = pymunk.Poly(action, flip.local(tuple((x - gx, y - gy) for x, y in poly)))
                ps.friction, ps.elasticity = scene.extra["tool_material"]
                ps.collision_type = CT_ACTION
                index_of[ps] = len(scene.bodies)
                space.add(ps)
            walls = {b.index for b in scene.bodies if b.is_wall}
            contacts = _Contacts(index_of, walls, action, flip)
            space.on_collision(CT_ACTION, None, begin=contacts.begin)
        return _run(space, rule, contacts, bodies, action, scene, max_steps, frame_every, flip)


def _verts(flip: _Flip, verts: tuple[tuple[float, float], ...], body: Body) -> list[tuple[float, float]]:
    # Dynamic shapes are local to their body; static ones hang on the static body in world units.
    return flip.local(verts) if body.dynamic else flip.world(verts, body.position)


def _pose(flip: _Flip, pb: pymunk.Body) -> tuple[float, float, float]:
    x, y = flip.point(tuple(pb.position))
    return (x, y, flip.spin(pb.angle))


def _poses(bodies: list[pymunk.Body | None], scene: Scene, action: pymunk.Body | None,
           flip: _Flip) -> tuple:
    out = []
    for body, pb in zip(scene.bodies, bodies, strict=True):
        if pb is None:
            out.append((body.position[0], body.position[1], body.angle))
        else:
            out.append(_pose(flip, pb))
    if action is not None:
        out.append(_pose(flip, action))
    return tuple(out)


def _run(space: pymunk.Space, rule: _Rule, contacts: _Contacts | None, bodies: list,
         action: pymunk.Body | None, scene: Scene, max_steps: int, frame_every: int,
         flip: _Flip) -> Trace:
    goal = bodies[scene.goal.body1]
    chain: Motion | None = None
    last_v, last_w, last_dv, last_dw = (0.0, 0.0), 0.0, (0.0, 0.0), 0.0
    frames: list[Frame] = []
    if frame_every > 0:
        frames.append(Frame(0, _poses(bodies, scene, action, flip)))
    # pymunk's Space.step only adds Python bookkeeping (deferred adds/removes, post-step callbacks)
    # that rollouts never use; the first call runs it (and its body checks), later ones go straight
    # to cpSpaceStep, which halves a rollout's time (benchmarks/speed_vtools.py).
    space.step(0.0)
    handle = space._space
    cp_step = _cp.cpSpaceStep
    solved = False
    n = 0
    for n in range(1, max_steps + 1):
        rule.time += STEP_TIME  # main.js:1462: the clock moves before the sub-steps
        if contacts is not None:
            contacts.step = n
        if contacts is not None and contacts.hit is None:
            for _ in range(SUBSTEPS):
                cp_step(handle, SUB_DT)
                if contacts.pending is not None:
                    contacts.settle()
        else:
            for _ in range(SUBSTEPS):
                cp_step(handle, SUB_DT)
        if chain is None and goal is not None:
            v, w = goal.velocity, goal.angular_velocity
            dv, dw = (v[0] - last_v[0], v[1] - last_v[1]), w - last_w
            if contacts is not None and contacts.first_step is not None and (
                math.hypot(dv[0] - last_dv[0], dv[1] - last_dv[1]) > CHAIN_JERK
                or abs(dw - last_dw) > CHAIN_SPIN_JERK
            ):
                chain = Motion(n, flip.point(tuple(goal.position)), flip.vector((v[0], v[1])), flip.spin(w))
            last_v, last_w, last_dv, last_dw = (v[0], v[1]), w, dv, dw
        solved = rule.won()
        if frame_every > 0 and (n % frame_every == 0 or solved or n == max_steps):
            frames.append(Frame(n, _poses(bodies, scene, action, flip)))
        if solved:
            break
    return Trace(
        steps=n, solved=solved,
        first_contact=tuple(sorted(contacts.first)) if contacts else (),
        first_contact_step=contacts.first_step if contacts else None,
        first_collision=contacts.hit if contacts else None,
        chain=chain, frames=tuple(frames),
    )
