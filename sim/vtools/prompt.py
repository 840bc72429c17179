"""The appendix Virtual-Tool prompt, with `<RED_OBJECT_SHAPE>` described from the chosen tool."""

from __future__ import annotations

import math
from functools import cache
from importlib import resources

from sim.coords import ImageFrame
from sim.vtools.geometry import Poly
from sim.vtools.levels import Level
from sim.vtools.scenes import WORLD_SIZE
from sim.vtools.tools import check_tool

PLACEHOLDER = "<RED_OBJECT_SHAPE>"  # paper, Appendix "Virtual-Tool" prompt
ROUND_MIN_VERTS = 10  # a convex piece with this many vertices or more is drawn as a curve
PARALLEL_TOL = 1e-6  # |cross| of unit edge directions below this counts as parallel


@cache
def _template() -> str:
    return (resources.files("sim") / "data" / "vtools" / "prompt.txt").read_text(encoding="utf-8")


def _unit(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    return dx / n, dy / n


def _kind(piece: Poly, width: float, height: float) -> str:
    n = len(piece)
    if n == 3:
        return "TRIANGLE"
    if n >= ROUND_MIN_VERTS:
        return "BALL" if abs(width - height) <= 0.05 * max(width, height) else "ELLIPSE"
    if n == 4:
        e = [_unit(piece[i], piece[(i + 1) % 4]) for i in range(4)]
        par = [abs(e[i][0] * e[i + 2][1] - e[i][1] * e[i + 2][0]) < PARALLEL_TOL for i in range(2)]
        right = all(abs(e[i][0] * e[(i + 1) % 4][0] + e[i][1] * e[(i + 1) % 4][1]) < PARALLEL_TOL
                    for i in range(4))
        if right:
            return "SQUARE" if abs(width - height) < 1e-9 else "BAR"
        if all(par):
            return "PARALLELOGRAM"
        if any(par):
            return "TRAPEZOID"
    return "POLYGON"


def describe_tool(polys: tuple[Poly, ...]) -> str:
    """The tool's shape in the prompt's words, with its size in image pixels (width x height)."""
    xs = [v[0] for p in polys for v in p]
    ys = [v[1] for p in polys for v in p]
    frame = ImageFrame(WORLD_SIZE, WORLD_SIZE)
    w = frame.length_to_image(max(xs) - min(xs))
    h = frame.length_to_image(max(ys) - min(ys))
    if len(polys) == 1:
        kind = _kind(polys[0], max(xs) - min(xs), max(ys) - min(ys))
    else:
        kind = f"COMPOUND of {len(polys)} convex pieces"
    return f"{kind} of about {round(w)}x{round(h)} pixels (width x height), placed by its centre, never rotated"


def prompt_text(level: Level, tool: str | None) -> str:
    """The prompt for one level and tool; `<image>` marks where the scene image goes."""
    return _template().replace(PLACEHOLDER, describe_tool(level.tools[check_tool(tool)]))
