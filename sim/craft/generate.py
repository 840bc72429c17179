"""New CRAFT scenes, seeded: CRAFT's 20 scene types with its layouts, ranges and object rules.

Each `_sceneN` follows `Testbed/Tests/SVQA/Scenes/SceneNSimulation.h` (github hucvl/craft, commit
85c50b2), the object rules `Tests/SVQA/SimulationBase.h` and `SimulationObject.h`:
  - bodies are made in this order: left wall, right wall, ground, then the scene's own list (the
    basket first); uniqueIDs run N-1 .. 0 in that order;
  - a random dynamic object draws shape (of 3), colour (of 8) and size (of 2) uniformly; a triple
    already in the scene is drawn again, keeping what the slot fixes (e.g. "a circle");
  - dynamic objects start at angle pi (the float), static ones are black and large;
  - positions, angles and speeds drawn in a range use a uniform draw in that range
    (upstream: std::uniform_real_distribution on a hardware seed; here numpy, seeded).
Upstream cannot reproduce its own scenes (time and hardware seeds); these are reproducible from
the seed. One deviation: Scene 7's last slot (a large circle of random colour) is silently left out
upstream when its colour repeats a large circle already there; here its colour is drawn again.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sim.craft.simulate import DIRECTIONS, SHAPE_CODES, SIZE_CODES, CraftSceneError, STEP_COUNT

PI = float(np.float32(3.14159265))  # SimulationObject.h's M_PI on Linux
DYNAMIC_SHAPES = ("cube", "triangle", "circle")
COLORS = ("gray", "red", "blue", "green", "brown", "purple", "cyan", "yellow")
SIZES = ("small", "large")
_FRICTION, _RESTITUTION, _DENSITY = 0.1, 0.2, 50.0


def _f32(value: float) -> float:
    return float(np.float32(value))


class _Builder:
    """Collects one scene's objects in creation order."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.objects: list[dict[str, Any]] = []
        self.used: set[tuple[str, str, str]] = set()
        for shape in ("wall_l", "wall_r", "ground"):  # SimulationBase::CreateBoundaries
            self._add(shape, "black", "large", 0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def u(self, lo: float, hi: float) -> float:
        """A uniform draw between lo and hi (either order), as a float32."""
        return _f32(self.rng.uniform(min(lo, hi), max(lo, hi)))

    def pick(self, options: tuple) -> Any:
        return options[int(self.rng.integers(len(options)))]

    def distinct_colors(self, n: int) -> list[str]:
        return [COLORS[i] for i in self.rng.permutation(len(COLORS))[:n]]

    def _add(self, shape: str, color: str, size: str, body_type: int, x: float, y: float, angle: float,
             vx: float, vy: float) -> None:
        if body_type == 0:
            mass = (0.0, 0.0, 0.0, 0.0)
        else:
            from craft_native import mass_data

            mass = mass_data(SHAPE_CODES[shape], SIZE_CODES[size], _DENSITY)
        self.objects.append({
            "2dCoords": [_f32(x), _f32(y)], "2dLinearVelocity": [_f32(vx), _f32(vy)], "active": True,
            "allowSleep": True, "angle": _f32(angle), "angularDamping": 0.0, "angularVelocity": 0.0,
            "awake": True, "bodyType": body_type, "bullet": False, "color": color, "density": _DENSITY,
            "fixedRotation": False, "friction": _f32(_FRICTION), "gravityScale": 1.0, "linearDamping": 0.0,
            "massData-I": mass[3], "massData-centerX": mass[1], "massData-centerY": mass[2],
            "massData-mass": mass[0], "restitution": _f32(_RESTITUTION), "shape": shape, "size": size,
        })

    def static(self, shape: str, x: float, y: float, angle: float = 0.0) -> None:
        self._add(shape, "black", "large", 0, x, y, angle, 0.0, 0.0)

    def platform(self, x: float, y: float, angle: float = 0.0) -> None:
        self.static("platform", x, y, angle)

    def dynamic(self, x: float, y: float, vx: float, vy: float, shape: str, color: str, size: str) -> None:
        """An object of fixed kind (upstream AddDynamicObject: no uniqueness check)."""
        self._add(shape, color, size, 2, x, y, PI, vx, vy)

    def random(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0, shape: str | None = None,
               size: str | None = None, keep: tuple[str, ...] = ()) -> None:
        """A random object (upstream AddRandomDynamicObject): `shape`/`size` fix the first draw,
        `keep` what a redraw keeps."""
        triple = (shape or self.pick(DYNAMIC_SHAPES), self.pick(COLORS), size or self.pick(SIZES))
        for _ in range(1000):
            if triple not in self.used:
                break
            triple = (triple[0] if "shape" in keep else self.pick(DYNAMIC_SHAPES), self.pick(COLORS),
                      triple[2] if "size" in keep else self.pick(SIZES))
        else:  # cannot happen with CRAFT's at most 10 objects of 48 kinds
            raise CraftSceneError("no distinct object left for this slot", field="simulation_id")
        self.used.add(triple)
        self.dynamic(x, y, vx, vy, triple[0], triple[1], triple[2])

    def circle(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        self.random(x, y, vx, vy, shape="circle", keep=("shape",))


def _scene1(b: _Builder, ball: bool = False) -> None:
    b.static("basket", b.u(-3, 3), -1.2)
    b.platform(b.u(-13, -11), b.u(5, 7))
    b.platform(b.u(11, 13), b.u(5, 7))
    b.platform(-18, b.u(15, 17), 4 * PI / 5)
    if ball:  # Scene 18: a static ball instead of the two middle platforms
        b.static("static_ball", -4, 25)
    else:
        b.platform(-5, 18, 51 * PI / b.u(51.2, 57.0))
        b.platform(16, b.u(22, 26), 51 * PI / b.u(51.2, 57.0))
    b.random(b.u(-10, -7), 9)
    b.random(b.u(10, 15), 9)
    b.random(22, 17, -10, -4)
    b.random(-10, b.u(35, 45), 3, -8)
    b.random(16, 30, -21, -5)


def _scene2(b: _Builder) -> None:
    b.static("basket", b.u(1, 7), -1.2)
    b.platform(17, 19)
    b.platform(9, 19)
    b.static("ramp", 11, 19)
    b.platform(-26.5, 12, 6 * PI / 7)
    b.platform(-7.5, b.u(5, 7))
    b.platform(17, b.u(5, 7))
    circles, stack = b.distinct_colors(4), b.distinct_colors(6)
    for color, (x, y) in zip(stack, ((3, 20), (5.2, 20), (7.4, 20), (4, 22), (6.2, 22), (5, 24))):
        b.dynamic(x, y, 0, 0, "cube", color, "small")
    b.dynamic(22, 20, b.pick((-24, -28, -25, -18, -19)), 0, "circle", circles[0], b.pick(SIZES))
    b.dynamic(-22, b.u(19, 35), 0, b.u(-9, 0), "circle", circles[1], b.pick(SIZES))
    b.dynamic(b.u(-12, -4), 8, 0, 0, "circle", circles[2], b.pick(SIZES))
    b.dynamic(22, 8, b.u(-29, -20), 0, "circle", circles[3], b.pick(SIZES))


def _scene3(b: _Builder, mirrored: bool = False) -> None:
    bottom = b.u(1, 4)
    b.static("basket", 21, -1.2)
    for x in (-10, -2, 9.5):
        b.platform(x, bottom)
    if mirrored:  # Scene 16
        b.platform(16, b.u(18.8, 20.6), -4 * PI / 5)
    else:
        b.platform(-13, b.u(18.8, 19.6), 4 * PI / 5)
    b.platform(b.u(-13, -11), 9.2)
    b.platform(b.u(8, 13), 9.2)
    if mirrored:
        b.random(18, b.u(26, 35))
        b.circle(18, 11.2, b.u(-10, -5))
    else:
        b.random(-18, b.u(26, 35))
        b.circle(-18, 11.2, b.u(5, 10))
    b.circle(-18, bottom + 2, b.u(5, 10))


def _scene4(b: _Builder) -> None:
    b.static("basket", 21, -1.2)
    h1, h2, h3, h4 = b.u(22, 24), b.u(15, 17), b.u(9, 11), b.u(3, 5)
    for x, y in ((-18, h1), (-8, h1), (-2, h1), (-18, h2), (-9, h2), (-18, h3), (-18, h4), (-4, h4), (9.5, h4)):
        b.platform(x, y)
    b.circle(b.u(-17, -15), 24.5, b.u(5, 15))
    b.circle(b.u(-18, -16), 17.8, b.u(5, 15))
    b.circle(b.u(-18, -17), 11.5, b.u(5, 15))
    b.circle(-18, 5.5, b.u(5, 15))


def _scene5(b: _Builder) -> None:
    b.static("basket", b.u(-5, 5), -1.2)
    b.static("ramp", b.u(-9, -5), 11, math.pi / 2)
    b.platform(-11, 11)
    b.platform(-18, 11)
    b.platform(b.u(8, 13), 21, 30 * PI / b.u(31, 35))
    b.platform(16, 6, -15 * PI / b.u(16, 19))
    b.platform(12, b.u(12, 14))
    b.circle(b.u(-20, -18), 13.5, b.u(30, 39))
    b.random(12, 23)
    b.random(12, 16)


def _scene6(b: _Builder) -> None:
    b.static("basket", b.u(5, 10), -1.2)
    b.platform(-12, 28, 5 * PI / b.u(6.25, 7))
    b.platform(16, 14, -15 * PI / b.u(16, 19))
    b.platform(5, b.u(17, 20), PI)
    low = b.u(3, 9)
    b.platform(-5, low, PI)
    b.platform(-19, low, PI)
    b.random(-12, 31, 0, -15)
    b.circle(4, b.u(17, 20) + 2, -8)
    b.circle(b.u(-20, -16), low + 2, b.u(3, 8))


def _scene7(b: _Builder) -> None:
    b.static("basket", b.u(17, 20), -1.2)
    b.platform(b.u(-15, -12), b.u(16, 18), 7 * PI / 8)
    b.platform(7, b.u(8, 9), 7 * PI / 8)
    b.platform(-10, b.u(8, 9), PI)
    x = b.u(10, 34)
    b.platform(10, b.u(21, 23), -x * PI / (x + 2))
    b.random(-12, 25)
    b.random(-15, 38)
    b.random(10, 26)
    b.random(-12, 11, b.u(3, 6), 0, shape="circle", size="large", keep=("shape", "size"))


def _scene8(b: _Builder) -> None:
    b.static("basket", b.u(19, 22), b.u(17, 20))
    top = b.u(28, 30)
    b.platform(b.u(-11, -9), top - 2, 4 * PI / 5)
    b.platform(b.u(-1, 1), top, 4 * PI / 5)
    bottom = b.u(6, 8.5)
    b.platform(-17, bottom, PI)
    for layer, x in enumerate((-2.8, 3.3, 9.3)):
        b.platform(x, bottom + 4.6 + 3.25 * layer, -4 * PI / 5)
    b.random(-12, top + b.u(26, 38))
    b.random(-2, top + b.u(26, 38))
    b.random(b.u(-13, -1), top + b.u(43, 52))
    b.circle(-b.u(15, 17), bottom + 2, b.u(24, 33))


def _scene9(b: _Builder) -> None:
    b.static("basket", b.u(-1, 1), -1.2)
    top = b.u(28, 31)
    b.platform(7, top, PI)
    b.platform(-7, top, PI)
    b.platform(-b.u(16, 18), b.u(24, 25), b.u(7.5, 8.5) * PI / 9)
    b.platform(b.u(16, 18), b.u(24, 25), -b.u(7.5, 8.5) * PI / 9)
    middle = b.u(14, 16)
    b.platform(b.u(4.5, 5.5), middle, PI)
    b.platform(-b.u(4.5, 5.5), middle, PI)
    b.platform(-b.u(12, 14), b.u(5, 6.5), b.u(7.5, 8.25) * PI / 9)
    b.platform(b.u(12, 14), b.u(5, 6.5), -b.u(7.5, 8.25) * PI / 9)
    b.circle(b.u(1.5, 12.5), top + 1.5, b.u(20, 40))
    b.circle(-b.u(1.5, 12.5), top + 1.5, -b.u(20, 40))
    b.random(-b.u(8, 12), middle + 1.5)
    b.random(b.u(8, 12), middle + 1.5)


def _scene10(b: _Builder) -> None:
    b.static("basket", b.u(2, 6), -1.2)
    height = b.u(26, 30)
    b.platform(-8, height, 44 * PI / b.u(51.2, 57))
    b.platform(-17, 17, 43 * PI / b.u(51.2, 57))
    b.platform(b.u(14, 18), 18, -46 * PI / b.u(51.2, 57))
    b.platform(b.u(-10, -6), b.u(3, 8))
    b.random(-8, height + 4)
    b.random(-19, b.u(25, 36))
    b.random(16, b.u(29, 36))


def _scene11(b: _Builder) -> None:
    b.static("basket", b.u(-21, -18), -1.2)
    right, left = b.u(12.5, 15), b.u(-12.5, -11)
    b.platform(right, 5)
    b.platform(left, 5)
    b.static("static_ball", 1, b.u(2.5, 4.5))
    x = b.u(4.5, 5.5)
    b.platform(right + 1, 32, PI / x)
    b.platform(left + 5, b.u(15.5, 21.5), PI / 5)
    b.random(right + 2, 6.5, b.u(-21.5, -15.5))
    b.random(left - 2, 6.5, b.u(15.5, 21.5))
    b.random(right + 2, 38.5, -PI, -x)


def _scene12(b: _Builder) -> None:
    b.static("basket", b.u(-2, 7), -1.2)
    right_y, right_x = b.u(5, 9), b.u(14, 17)
    b.platform(right_x, right_y)
    left_y, left_x = b.u(25, 35), b.u(-17, -14)
    b.platform(b.u(7, 10), 19, PI / 3)
    b.platform(-2, 14, -PI / 3)
    b.platform(-9, b.u(10, 15), -PI / 4)
    b.static("static_ball", -2, 27)
    b.random(left_x - 3, left_y + 8, 5)
    b.random(b.u(-4, 6), 56.5)
    b.random(b.u(-4, 9), 49.5)
    b.circle(right_x + 3, right_y + 3, -5)


def _scene13(b: _Builder) -> None:
    b.static("basket", b.u(-21, -15), -1.2)
    balls = [(b.u(-7, -5), b.u(5, 10)), (b.u(-13, -11), b.u(15, 20)), (b.u(-19, -17), b.u(25, 30))]
    for x, y in balls:
        b.static("static_ball", x, y)
    ramps = []
    for x_range, y_range in (((14.5, 19), (34, 38)), ((14, 22), (22, 26))):
        angle, x, y = b.u(PI / 7, PI / 5), b.u(*x_range), b.u(*y_range)
        b.platform(x, y, angle)
        length = b.u(1.5, 2)
        b.platform(x - math.cos(angle) * 8 * length, y - math.sin(angle) * 8 * length, angle)
        ramps.append((angle, x, y))
    for _ in range(2):
        b.random(b.u(balls[1][0] - 8, balls[1][0] + 8), b.u(35, 48))
    for angle, x, y in (ramps[1], ramps[0]):  # upstream: the lower ramp's object first
        offset, speed = b.u(-1, 1), b.u(-2, 0)
        b.random(x + offset, y + 1, speed * math.cos(angle), speed * math.sin(angle))


def _scene14(b: _Builder) -> None:
    b.static("basket", b.u(-1.5, 1.5), -1.2)
    b.platform(-12, 12)
    b.platform(7, 30, PI / b.u(4, 7))
    b.platform(-17, 28, -PI / b.u(4, 7))
    b.random(-16, 14, b.u(3, 7), 0, shape="circle")
    b.random(7, b.u(32, 34))
    b.random(-17, b.u(36, 38))


def _scene15(b: _Builder) -> None:
    basket_x = b.u(8, 16)
    b.static("basket", basket_x, 10)
    b.platform(basket_x, 10 - 4.12)
    incline_y = b.u(25, 29)
    b.platform(18, incline_y, PI / 6)
    b.platform(-8, 12, PI / 6)
    b.platform(-8 - math.cos(PI / 6) * 16, 12 - math.sin(PI / 6) * 16, PI / 6)
    b.platform(-12, 36, -PI / b.u(3, 5))
    b.random(-12, 40)
    b.random(18, incline_y + 5)
    v = b.u(15, 23)
    b.random(-10, 12.5, v, v)


def _scene17(b: _Builder) -> None:
    b.static("basket", 21, -1.2)
    h1 = b.u(25, 27)
    b.platform(-18, h1)
    h2 = b.u(16, 19)
    b.platform(-18, h2)
    b.platform(-11, h2)
    h3 = b.u(10, 13)
    b.platform(b.u(11, 15), h3)
    h4 = b.u(3, 5)
    for x in (-18, -4, 8.5):
        b.platform(x, h4)
    b.circle(b.u(-17, -15), h1 + 1.5, b.u(9, 15))
    b.circle(b.u(-18, -16), h2 + 1.5, b.u(9, 15))
    b.random(b.u(16, 18), h3 + 1.5, b.u(-10, -5))
    b.circle(-18, 5.5, b.u(9, 15))


def _scene19(b: _Builder) -> None:
    b.static("basket", b.u(-19, -15), -1.2)
    b.platform(17, 19)
    b.static("ramp", 11, 19)
    b.platform(-26.5, b.u(11, 14), 6 * PI / 7)
    b.platform(-7.5, b.u(5, 7))
    b.platform(17, b.u(5, 7))
    b.circle(22, 20, b.pick((-24, -28, -25, -18, -19)))
    b.random(-22, b.u(19, 35), 0, b.u(-9, 0))
    b.random(b.u(-12, -4), 8)
    b.random(22, 8, b.u(-29, -20))


def _scene20(b: _Builder) -> None:
    b.static("basket", b.u(15, 20), -1.2)
    y = b.u(6, 8)
    b.platform(0, y)
    b.platform(b.u(3, 7), y)
    b.platform(-18, b.u(13, 16), -PI / b.u(4, 5))
    b.platform(-8, 28, PI / 6)
    b.platform(7, 37, PI / 6)
    y3 = b.u(42, 46)
    b.random(10, y3, -1, -1)
    b.random(1, y3 - 4, -1, -1)
    b.random(-10, y3 - 12, -1.5, -1.5, shape="triangle", keep=("shape",))


SCENES: dict[int, Callable[[_Builder], None]] = {
    1: _scene1, 2: _scene2, 3: _scene3, 4: _scene4, 5: _scene5, 6: _scene6, 7: _scene7, 8: _scene8,
    9: _scene9, 10: _scene10, 11: _scene11, 12: _scene12, 13: _scene13, 14: _scene14, 15: _scene15,
    16: lambda b: _scene3(b, mirrored=True), 17: _scene17, 18: lambda b: _scene1(b, ball=True),
    19: _scene19, 20: _scene20,
}


def generate_scene(simulation_id: int, rng: np.random.Generator) -> dict[str, Any]:
    """A step-0 scene spec of CRAFT scene type `simulation_id` (1-20), drawn from `rng`."""
    if simulation_id not in SCENES:
        raise CraftSceneError(f"simulation_id must be 1..{len(SCENES)}", field="simulation_id")
    builder = _Builder(rng)
    SCENES[simulation_id](builder)
    n = len(builder.objects)
    for i, obj in enumerate(builder.objects):
        obj["uniqueID"] = n - 1 - i
    return {"directions": {k: list(v) for k, v in DIRECTIONS.items()}, "objects": builder.objects}


def scene_line(video_index: int, simulation_id: int, seed: int) -> dict[str, Any]:
    """A scenes.jsonl line (as the dev set's) for a new video; the same arguments give the same scene."""
    rng = np.random.default_rng([seed, simulation_id, video_index])
    controller = {"simulationID": simulation_id, "offline": True, "width": 256, "height": 256,
                  "inputScenePath": "", "stepCount": STEP_COUNT}
    return {"video_index": video_index, "simulation_id": simulation_id, "controller": controller,
            "scene_spec": generate_scene(simulation_id, rng)}
