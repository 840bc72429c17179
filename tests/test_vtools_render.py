"""Virtual Tools pictures (shared sim/render.py): PNG size and remapped colours, rollout GIF."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from sim.render import PALETTE
from sim.scene import Color
from sim.vtools import VToolsEnvironment


def _rgb(data: bytes) -> np.ndarray:
    image = Image.open(io.BytesIO(data))
    assert image.size == (256, 256)
    return np.asarray(image.convert("RGB"))


def _has(pixels: np.ndarray, color: Color) -> bool:
    return bool((pixels == np.array(PALETTE[color], dtype=np.uint8)).all(axis=-1).any())


def test_png_colours() -> None:
    env = VToolsEnvironment()
    plain = _rgb(env.render_png("Chaining"))
    for color in (Color.WHITE, Color.BLACK, Color.GREEN, Color.BLUE, Color.DARK_GRAY):
        assert _has(plain, color)
    assert not _has(plain, Color.RED)
    tooled = _rgb(env.render_png("Chaining", [50, 550], "world", "obj1"))
    assert _has(tooled, Color.RED)
    assert _has(_rgb(env.render_png("Falling_A")), Color.GRAY)  # the dynamic container


def test_gif_frames() -> None:
    env = VToolsEnvironment()
    image = Image.open(io.BytesIO(env.render_gif("Basic", [87, 419], "world", "obj1")))
    assert image.size == (256, 256) and image.n_frames > 10
    invalid = Image.open(io.BytesIO(env.render_gif("Basic", [130, 80], "world", "obj3")))
    assert invalid.n_frames == 1
