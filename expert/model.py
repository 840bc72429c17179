"""The success classifier: a small CNN over the one-hot scene, the action fused by FiLM and local features.

In the spirit of PHYRE's DQN (`agents/nets.py` ResNet18FilmAction): the scene image, one-hot over
PHYRE's 7 colours, goes through a convolutional encoder once per task; each action (x, y, r) is
scored against it. Fusion: the encoder's feature maps are sampled at the ball (centre and four points
at distance r), concatenated with Fourier features of the action, and the hidden layer is modulated
by FiLM from the pooled scene vector. Scene encoding is done once, so thousands of actions cost only
the small head.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from sim.coords import ImageFrame
from sim.phyre.actions import MAX_RADIUS, MIN_RADIUS, POSITION_SCALE
from sim.render import raster
from sim.scene import Scene

N_COLORS = 7  # PHYRE's colours WHITE..BLACK (PHYRE.md "Scene schema"); one one-hot channel each
RASTER_SIZE = 256  # `sim.render.raster` is 256 x 256
OBS_SIZE = 64  # observation side: 256 px max-pooled 4x4 (thin bars survive max-pooling)
FOURIER_BANDS = 4  # sin/cos of the action at pi * 2^k, k < 4
CHECKPOINT_VERSION = 1
DEFAULT_WIDTH = 32  # encoder channels: trains on 2 CPU cores in a session (chosen on PHYRE cross fold 0)
DEFAULT_HIDDEN = 128  # head width: 10,000 actions scored in well under 1 s on one core


@dataclass(frozen=True, slots=True)
class ModelConfig:
    """Sizes of the network (stored in every checkpoint; loading rebuilds the model from it)."""

    width: int = DEFAULT_WIDTH
    hidden: int = DEFAULT_HIDDEN


def observation(scene: Scene) -> np.ndarray:
    """The model input of a scene: (N_COLORS, OBS_SIZE, OBS_SIZE) uint8 one-hot, row 0 at the top."""
    # One bit per colour, OR-ed over each 4 x 4 cell (the max-pool of the one-hot), then unpacked.
    bits = np.left_shift(np.uint8(1), np.clip(raster(scene), 0, N_COLORS - 1))
    pool = RASTER_SIZE // OBS_SIZE
    pooled = np.bitwise_or.reduce(bits.reshape(OBS_SIZE, pool, OBS_SIZE, pool), axis=(1, 3))
    return (pooled >> np.arange(N_COLORS, dtype=np.uint8)[:, None, None]) & 1


def _conv(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU())


class _Block(nn.Module):
    def __init__(self, channels: int) -> None:
        super().__init__()
        self.body = nn.Sequential(_conv(channels, channels), nn.Conv2d(channels, channels, 3, 1, 1, bias=False),
                                  nn.BatchNorm2d(channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.body(x))


@dataclass(frozen=True, slots=True)
class SceneFeatures:
    """What the encoder gives for a batch of scenes: two feature maps and the FiLM parameters."""

    fine: torch.Tensor  # B x C x 32 x 32
    coarse: torch.Tensor  # B x 2C x 16 x 16
    gamma: torch.Tensor  # B x hidden
    beta: torch.Tensor  # B x hidden


def action_features(actions: torch.Tensor) -> torch.Tensor:
    """(N x 3) normalised actions -> raw values plus sin/cos Fourier features."""
    scaled = actions[:, :, None] * (math.pi * 2.0 ** torch.arange(FOURIER_BANDS, dtype=actions.dtype))
    return torch.cat([actions, scaled.sin().flatten(1), scaled.cos().flatten(1)], dim=1)


def sample_points(actions: torch.Tensor) -> torch.Tensor:
    """Grid-sample points (N x 5 x 2, in [-1, 1], y down) at the ball centre and at distance r around it.

    World to image goes through `sim.coords.ImageFrame` (the one conversion); image pixels (edges at
    0 and 256) then map linearly onto grid_sample's [-1, 1] (align_corners=False).
    """
    frame = ImageFrame(RASTER_SIZE, RASTER_SIZE)
    x, y = frame.to_image(actions[:, 0] * POSITION_SCALE, actions[:, 1] * POSITION_SCALE)
    r = frame.length_to_image(MIN_RADIUS + actions[:, 2] * (MAX_RADIUS - MIN_RADIUS))
    half = RASTER_SIZE / 2
    x, y, r = x / half - 1, y / half - 1, r / half
    zero = torch.zeros_like(r)
    dx = torch.stack([zero, -r, r, zero, zero], dim=1)
    dy = torch.stack([zero, zero, zero, r, -r], dim=1)  # +r is below the ball (image y down)
    return torch.stack([x[:, None] + dx, y[:, None] + dy], dim=2)


class ExpertNet(nn.Module):
    """p(success | scene, action) as a logit."""

    N_POINTS = 5

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        w, h = config.width, config.hidden
        self.stem = nn.Sequential(_conv(N_COLORS + 2, w), _conv(w, w, 2), _Block(w))  # 32 x 32
        self.down = nn.Sequential(_conv(w, 2 * w, 2), _Block(2 * w))  # 16 x 16
        self.top = nn.Sequential(_conv(2 * w, 4 * w, 2), _Block(4 * w))  # 8 x 8
        self.film = nn.Linear(8 * w, 2 * h)
        n_in = self.N_POINTS * 3 * w + 3 + 6 * FOURIER_BANDS
        self.head_in = nn.Linear(n_in, h)
        self.head = nn.Sequential(nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, 1))
        ramp = torch.linspace(-1, 1, OBS_SIZE)
        self.register_buffer("coords", torch.stack(torch.meshgrid(ramp, ramp, indexing="ij"))[None], persistent=False)

    def encode(self, obs: torch.Tensor) -> SceneFeatures:
        """Encode scenes (B x N_COLORS x 64 x 64, any dtype) once."""
        x = torch.cat([obs.float(), self.coords.expand(obs.shape[0], -1, -1, -1)], dim=1)
        fine = self.stem(x)
        coarse = self.down(fine)
        top = self.top(coarse)
        pooled = torch.cat([top.mean(dim=(2, 3)), top.amax(dim=(2, 3))], dim=1)
        gamma, beta = self.film(pooled).chunk(2, dim=1)
        return SceneFeatures(fine, coarse, gamma, beta)

    def score(self, features: SceneFeatures, actions: torch.Tensor) -> torch.Tensor:
        """Logits (B x A) of actions (B x A x 3): A actions against each of the B encoded scenes."""
        b, a, _ = actions.shape
        flat = actions.reshape(b * a, 3)
        grid = sample_points(flat).reshape(b, a, self.N_POINTS, 2)
        fine = F.grid_sample(features.fine, grid, align_corners=False)  # B x C x A x 5
        coarse = F.grid_sample(features.coarse, grid, align_corners=False)
        local = torch.cat([fine, coarse], dim=1).permute(0, 2, 1, 3).reshape(b * a, -1)
        hidden = self.head_in(torch.cat([local, action_features(flat)], dim=1)).reshape(b, a, -1)
        hidden = hidden * (1 + features.gamma[:, None]) + features.beta[:, None]
        return self.head(hidden)[..., 0]


def save_checkpoint(path: Path, model: ExpertNet, *, step: int, seed: int, logit_offset: float,
                    meta: dict) -> None:
    """Config, state dict (float16 to keep it small), step, seed, calibration offset and metadata."""
    state = {k: (v.half() if v.is_floating_point() else v) for k, v in model.state_dict().items()}
    torch.save({"version": CHECKPOINT_VERSION, "config": asdict(model.config), "state_dict": state,
                "step": step, "seed": seed, "logit_offset": logit_offset, "meta": meta}, path)


def load_checkpoint(path: Path, device: str = "cpu") -> tuple[ExpertNet, dict]:
    """Rebuild the model from a checkpoint's config (eval mode) and return it with the checkpoint dict."""
    data = torch.load(path, map_location=device, weights_only=True)
    model = ExpertNet(ModelConfig(**data["config"]))
    model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in data["state_dict"].items()})
    model.to(device).eval()
    return model, data
