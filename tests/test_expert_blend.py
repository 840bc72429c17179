"""The blend weight of a stacked checkpoint: w = 1 is the stacked model, w = 0 its pixel base, between
them the weighted mean of the two logits; `vaora expert blend` writes such a copy."""

from __future__ import annotations

import json

import numpy as np
import pytest

from expert import stacked
from expert.weights import WEIGHTS_DIR, load_path
from service.commands.main import main as cli_main

TASK = "00002:017"
ACTIONS = np.random.default_rng(7).uniform(size=(400, 3))


def logit(p: np.ndarray) -> np.ndarray:
    return np.log(p) - np.log1p(-p)


@pytest.fixture(scope="module")
def blended(tmp_path_factory) -> dict[float, np.ndarray]:
    folder = tmp_path_factory.mktemp("blend")
    out = {}
    for w in (0.0, 0.5, 1.0):
        path = folder / f"w{w}.pt"
        stacked.with_blend(WEIGHTS_DIR / "full.pt", path, w)
        e = load_path(path, "full")
        e.memory = None  # the blend is of the networks; a memory refines p after it (test_expert_memory.py)
        out[w] = e.p_success(TASK, ACTIONS)
    return out


def test_weight_one_is_the_stacked_model(blended) -> None:
    original = load_path(WEIGHTS_DIR / "full.pt", "full")
    original.blend = 1.0  # whatever the shipped weight is
    original.memory = None
    assert np.array_equal(blended[1.0], original.p_success(TASK, ACTIONS))


def test_weight_zero_is_the_pixel_base(blended) -> None:
    pixel = load_path(WEIGHTS_DIR / "cnn-full.pt", "full").p_success(TASK, ACTIONS)
    assert np.allclose(blended[0.0], pixel, rtol=0, atol=1e-9)


def test_half_is_the_mean_of_the_two_logits(blended) -> None:
    valid = blended[1.0] > 0
    assert valid.sum() > 100
    mean = (logit(blended[0.0][valid]) + logit(blended[1.0][valid])) / 2
    assert np.allclose(logit(blended[0.5][valid]), mean, atol=1e-4)
    assert np.array_equal(blended[0.5] > 0, valid)  # INVALID actions stay exactly 0


def test_the_command_writes_a_copy_and_refuses_bad_weights(tmp_path, capsys) -> None:
    out = tmp_path / "half.pt"
    assert cli_main(["expert", "blend", "--weights", str(WEIGHTS_DIR / "full.pt"), "--blend", "0.5",
                     "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == {"out": str(out), "blend": 0.5}
    assert load_path(out, "full").blend == 0.5
    assert "w = 0.5" in out.with_suffix(".md").read_text()
    assert cli_main(["expert", "blend", "--weights", str(WEIGHTS_DIR / "full.pt"), "--blend", "1.5",
                     "--out", str(tmp_path / "bad.pt")]) == 2
    assert "[0, 1]" in capsys.readouterr().err
    assert not (tmp_path / "bad.pt").exists()
    with pytest.raises(ValueError, match="not a stacked checkpoint"):
        stacked.with_blend(WEIGHTS_DIR / "cnn-full.pt", tmp_path / "x.pt", 0.5)
