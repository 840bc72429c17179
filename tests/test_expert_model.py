"""The network: observation format, score shapes, checkpoint round trip, seeded determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from expert.model import N_COLORS, OBS_SIZE, ExpertNet, ModelConfig, load_checkpoint, observation, save_checkpoint
from sim.phyre.tasks import all_task_ids, load_scene

SEED = 0


def test_observation_is_one_hot_and_keeps_every_colour() -> None:
    scene = load_scene(all_task_ids()[7])
    obs = observation(scene)
    assert obs.shape == (N_COLORS, OBS_SIZE, OBS_SIZE) and obs.dtype == np.uint8
    assert obs.sum(axis=0).min() >= 1  # max-pooled one-hot: every cell has some colour
    colours = {int(b.color) for b in scene.bodies if not b.is_wall}
    assert all(obs[c].any() for c in colours)


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    torch.manual_seed(SEED)
    model = ExpertNet(ModelConfig(width=8, hidden=32)).eval()
    obs = torch.from_numpy(observation(load_scene(all_task_ids()[0])))[None]
    actions = torch.rand(1, 50, 3, generator=torch.Generator().manual_seed(SEED))
    save_checkpoint(tmp_path / "m.pt", model, step=3, seed=SEED, logit_offset=-1.0, meta={"x": 1})
    loaded, data = load_checkpoint(tmp_path / "m.pt")
    assert data["step"] == 3 and data["seed"] == SEED and data["config"] == {"width": 8, "hidden": 32}
    with torch.no_grad():
        a = model.score(model.encode(obs), actions)
        b = loaded.score(loaded.encode(obs), actions)
    assert a.shape == (1, 50)
    torch.testing.assert_close(a, b, atol=2e-2, rtol=2e-2)  # weights are stored in float16
