"""Pictures: PNG of the initial scene in PHYRE's colours, rollout GIF."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

import sim
from sim.render import PALETTE, raster
from sim.scene import Color

ENV = sim.get("phyre")


def _colours(png: bytes) -> set[tuple[int, int, int]]:
    image = Image.open(io.BytesIO(png))
    assert image.size == (256, 256)
    return {tuple(c) for c in np.asarray(image.convert("RGB")).reshape(-1, 3)}


def test_png_of_the_initial_scene_has_phyre_colours_and_no_red_ball() -> None:
    colours = _colours(ENV.render_png("00000:000"))
    assert PALETTE[Color.WHITE] in colours and PALETTE[Color.GREEN] in colours and PALETTE[Color.BLUE] in colours
    assert PALETTE[Color.RED] not in colours
    assert colours <= set(PALETTE.values())  # no anti-aliasing: exact palette colours only


def test_png_with_the_ball() -> None:
    assert PALETTE[Color.RED] in _colours(ENV.render_png("00000:000", [0.5, 0.9, 0.3], "normalized"))


def test_raster_is_row_zero_at_the_top() -> None:
    scene = ENV.scene("00000:000")
    image = raster(scene)
    green = scene.bodies[scene.goal.body1]
    x, y = green.position
    assert image[int(256 - y), int(x)] == Color.GREEN
    assert (image[:, 0] == Color.WHITE).all()  # the left wall lies outside the picture: not drawn


def test_rollout_gif_is_animated() -> None:
    gif = Image.open(io.BytesIO(ENV.render_gif("00000:000", [0.5, 0.9, 0.3], "normalized")))
    assert gif.size == (256, 256) and gif.format == "GIF" and gif.n_frames > 10
