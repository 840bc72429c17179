"""Pictures of scenes: a colour-index raster, a 256x256 PNG, and a rollout GIF (pillow).

Drawing never touches simulation state: it reads a Scene and, for a rollout, recorded poses.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

from sim.coords import IMAGE_SIZE, ImageFrame
from sim.engine import Frame
from sim.scene import Body, Circle, Color, Scene

# PHYRE's palette (`phyre/vis.py:31-41`, WAD_COLORS) by Color value; DARK_GRAY is ours (block zones).
PALETTE: dict[Color, tuple[int, int, int]] = {
    Color.WHITE: (255, 255, 255),
    Color.RED: (0xF3, 0x4F, 0x46),
    Color.GREEN: (0x6B, 0xCE, 0xBB),
    Color.BLUE: (0x18, 0x77, 0xF2),
    Color.PURPLE: (0x4B, 0x4A, 0xA4),
    Color.GRAY: (0xB9, 0xCA, 0xD2),
    Color.BLACK: (0, 0, 0),
    Color.LIGHT_RED: (0xFC, 0xDF, 0xE3),
    Color.DARK_GRAY: (0x40, 0x40, 0x40),
    # CRAFT's colours not in PHYRE (CRAFT's SimulationObject.h, getColor).
    Color.BROWN: (129, 74, 25),
    Color.CYAN: (41, 208, 208),
    Color.YELLOW: (255, 238, 51),
}
GIF_FRAME_MS = 50  # 20 frames per second of GIF
GIF_FRAME_EVERY = 6  # record one frame every 6 simulation steps (0.1 s in PHYRE)


def _draw_body(draw: ImageDraw.ImageDraw, frame: ImageFrame, body: Body,
               pose: tuple[float, float, float] | None, fill: int) -> None:
    px, py, angle = pose if pose is not None else (*body.position, body.angle)
    cos, sin = math.cos(angle), math.sin(angle)
    for shape in body.shapes:
        if isinstance(shape, Circle):
            cx, cy = frame.to_image(px, py)
            r = frame.length_to_image(shape.radius)
            draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=fill)
        else:
            points = [frame.to_image(px + cos * x - sin * y, py + sin * x + cos * y) for x, y in shape.vertices]
            draw.polygon(points, fill=fill)


def raster(scene: Scene, action_body: Body | None = None,
           poses: Sequence[tuple[float, float, float]] | None = None) -> np.ndarray:
    """A 256x256 uint8 array of Color values (row 0 at the top), bodies drawn in scene order.

    `poses` (x, y, angle per body, the action body last) draws a later state of a rollout.
    """
    frame = ImageFrame(scene.width, scene.height)
    image = Image.new("L", (IMAGE_SIZE, IMAGE_SIZE), int(Color.WHITE))
    draw = ImageDraw.Draw(image)
    bodies = list(scene.bodies) + ([action_body] if action_body is not None else [])
    # Sensors (goal regions, block zones) first so that solid bodies show on top of them.
    order = sorted(range(len(bodies)), key=lambda i: not bodies[i].sensor)
    for i in order:
        if bodies[i].is_wall:  # walls lie just outside the 256x256 area (docs/phyre.md "Walls")
            continue
        _draw_body(draw, frame, bodies[i], None if poses is None else poses[i], int(bodies[i].color))
    return np.asarray(image, dtype=np.uint8)


def to_rgb(indices: np.ndarray) -> np.ndarray:
    """Colour indices to an RGB uint8 array."""
    lut = np.zeros((256, 3), dtype=np.uint8)
    for color, rgb in PALETTE.items():
        lut[int(color)] = rgb
    return lut[indices]


def png(scene: Scene, action_body: Body | None = None, frame: Frame | None = None) -> bytes:
    """A 256x256 RGB PNG of the initial scene (or of a recorded frame), with the action object if given."""
    out = io.BytesIO()
    poses = None if frame is None else frame.poses
    Image.fromarray(to_rgb(raster(scene, action_body, poses))).save(out, format="PNG")
    return out.getvalue()


def gif(scene: Scene, action_body: Body | None, frames: Sequence[Frame]) -> bytes:
    """A rollout as an animated 256x256 GIF from recorded frames."""
    images = [Image.fromarray(to_rgb(raster(scene, action_body, f.poses))) for f in frames]
    if not images:
        images = [Image.fromarray(to_rgb(raster(scene, action_body)))]
    out = io.BytesIO()
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:], duration=GIF_FRAME_MS, loop=0)
    return out.getvalue()
