"""Scoring many actions of one scene: the trained networks' forward passes, without the repeated work.

The networks (`expert.model.ExpertNet`, `expert.objnet.ObjectNet`) are written for training on
batches of many scenes. Scoring one task's actions, several things there cost more than the
networks' own arithmetic: the padding of every action to `NEAREST` bodies (most scenes have fewer)
and of every body to the scene's most edges, the per-action product of each body's token with the
first body layer (it depends on the body only), and copying grid-sampled features into the head's
layout. Here the same operations run on the same values in the same order, so the pixel logits and
the relations are bitwise those of the training-time code; the object network's sums over bodies
skip the zero padding, which changes their rounding order only (p within ~1e-7;
`tests/test_expert_fast.py` compares them).

Every pass scores a multiple of `ROWS` actions (the last one padded with copies of its first row):
each action's result then never depends on which other actions were scored with it, or where it
was in the call (torch's CPU kernels give row-independent results once the row count is a
multiple of their vector width and past their small-matrix paths).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from expert.model import ExpertNet, SceneFeatures, action_features, sample_points
from expert.objects import FAR, SceneArrays, balls, fourier
from expert.objnet import FIRST_HIT, NEAREST, SURFACE, ObjectNet, action_fourier

# Actions per pass are a multiple of this: AVX-512 holds 16 floats, MKL's small-matrix paths end below 16.
ROWS = 64
CHUNK = 4096  # actions per pass at most (a multiple of ROWS; keeps the per-body tensors in cache)


def in_passes(actions: torch.Tensor, score: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
    """`score` over passes of at most CHUNK rows, each a multiple of ROWS (padded), for A x 3 actions."""
    out = []
    for start in range(0, len(actions), CHUNK):
        part = actions[start:start + CHUNK]
        n = len(part)
        pad = -n % ROWS
        if pad:
            part = torch.cat([part, part[:1].expand(pad, -1)])
        out.append(score(part)[:n])
    return torch.cat(out) if out else actions.new_zeros(0)


def pixel_logits(net: ExpertNet, features: SceneFeatures, actions: torch.Tensor) -> torch.Tensor:
    """`net.score` of A x 3 actions against one encoded scene (logits, A).

    The points are sampled as a 5 x A grid, so the sampled features come out as the rows of the
    head's input transposed (channel, point) x action, and the head's first layer is that same
    product computed as W x^T (which MKL rounds exactly as x W^T): no copy into the head's layout.
    """
    a = len(actions)
    grid = sample_points(actions).transpose(0, 1)[None]  # 1 x 5 x A x 2
    fine = F.grid_sample(features.fine, grid, align_corners=False).view(-1, a)  # (C x 5) x A
    coarse = F.grid_sample(features.coarse, grid, align_corners=False).view(-1, a)
    inputs = torch.cat([fine, coarse, action_features(actions).t()])  # head_in's input, transposed
    hidden = torch.addmm(net.head_in.bias[:, None], net.head_in.weight, inputs)  # hidden x A
    hidden.mul_((1 + features.gamma).t()).add_(features.beta.t())  # FiLM
    return _run(net.head, hidden.t())[:, 0]  # MKL reads the transposed rows as it would copied ones


def _run(layers: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """A Sequential of Linear and ReLU layers, each ReLU in place (same numbers, fewer buffers)."""
    for layer in layers:
        x = x.relu_() if isinstance(layer, nn.ReLU) else layer(x)
    return x


@dataclass(frozen=True, slots=True)
class Outlines:
    """A scene's body outlines grouped by kind, so that each action meets only real edges.

    `SceneArrays` pads every body to its scene's most edges, circles included; `relations` then
    masks the padding out. Here each group holds bodies with the same number of real edges.
    """

    polygons: tuple[tuple[torch.Tensor, torch.Tensor], ...]  # per edge count: body slots, n x edges x 4
    circles: torch.Tensor  # body slots of the circles
    circle: torch.Tensor  # their n x 3 (cx, cy, radius)


def outlines(arrays: SceneArrays) -> Outlines:
    """The outlines of one scene's bodies (`SceneArrays` with leading dim 1)."""
    is_circle = arrays.circle[0, :, 3] > 0
    edges = arrays.segment_mask[0].sum(-1)
    polygons = []
    for count in sorted(set(edges[~is_circle].tolist()) - {0}):
        slots = torch.nonzero(~is_circle & (edges == count))[:, 0]
        polygons.append((slots, arrays.segments[0, slots, :count]))
    circles = torch.nonzero(is_circle)[:, 0]
    return Outlines(tuple(polygons), circles, arrays.circle[0, circles, :3])


def surface_gaps(shapes: Outlines, bodies: int, bx: torch.Tensor, by: torch.Tensor,
                 r: torch.Tensor) -> torch.Tensor:
    """`relations`' gap between each ball's surface and each body's outline (A x bodies), same arithmetic."""
    gap = torch.full((len(bx), bodies), FAR)
    px, py = bx[:, :, None], by[:, :, None]  # A x 1 x 1
    for slots, seg in shapes.polygons:
        ax, ay, qx, qy = seg.unbind(-1)
        vx, vy = qx - ax, qy - ay
        t = (((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy).clamp_min(1e-12)).clamp(0, 1)
        gap[:, slots] = torch.hypot(px - (ax + t * vx), py - (ay + t * vy)).amin(-1)
    cx, cy, radius = shapes.circle.unbind(-1)
    gap[:, shapes.circles] = torch.hypot(bx - cx, by - cy) - radius
    return gap - r


def scene_relations(arrays: SceneArrays, shapes: Outlines, actions: torch.Tensor) -> torch.Tensor:
    """`expert.objects.relations` of A x 3 actions against one scene (A x bodies x BASIC_DIM), bitwise."""
    bx, by, r = (v[:, None] for v in balls(actions))  # A x 1
    x0, y0, x1, y1 = arrays.bbox[0].unbind(-1)
    dx, dy = bx - (x0 + x1) / 2, by - (y0 + y1) / 2
    surface = surface_gaps(shapes, len(x0), bx, by, r)
    overlap = torch.minimum(bx + r, x1) - torch.maximum(bx - r, x0)
    above = (by - r) - y1  # ball bottom over the body's top
    below = y0 - (by + r)
    candidate = (overlap > 0) & (above > -0.5 * r)
    gap = torch.where(candidate, above, torch.full_like(above, FAR))
    first = (gap == gap.amin(-1, keepdim=True)) & candidate
    feats = [dx, dy, surface, overlap, above.clamp(-1, 1), below.clamp(-1, 1), bx - x0, x1 - bx,
             first.float(), candidate.float(), r.expand_as(dx) * 8]
    return torch.stack(feats, -1)


@dataclass(frozen=True, slots=True)
class ObjectScene:
    """What the object network computes once per scene."""

    arrays: SceneArrays  # one scene (leading dim 1), trimmed to its bodies
    shapes: Outlines
    token_in: torch.Tensor  # bodies x hidden: the first body layer's token part, per body
    embedding: torch.Tensor  # 1 x 2e: template and task embeddings
    embedding_in: torch.Tensor  # 1 x hidden: the first body layer's embedding part


def object_scene(net: ObjectNet, arrays: SceneArrays, template: int, task: int) -> ObjectScene:
    """The per-scene part of `ObjectNet.forward` for one scene (`SceneArrays` with leading dim 1)."""
    ids = torch.tensor([template]), torch.tensor([task])
    embedding = torch.cat([net.template_embed(ids[0]), net.task_embed(ids[1])], -1)
    tokens = arrays.token[0]
    padded = torch.cat([tokens, tokens[:1].expand(-tokens.shape[0] % ROWS, -1)])  # same kernel as per action
    return ObjectScene(arrays, outlines(arrays), net.body_tok(padded)[:len(tokens)], embedding,
                       net.body_emb(embedding))


def object_logits(net: ObjectNet, scene: ObjectScene, actions: torch.Tensor,
                  base: torch.Tensor) -> torch.Tensor:
    """`ObjectNet.forward` of A x 3 actions against one scene, `base` (A) the pixel model's logits.

    Only the scene's real bodies are kept per action (up to NEAREST): `forward`'s padding rows are
    zeros times the mask, which add nothing to its sums and never win its max.
    """
    arrays = scene.arrays
    rel = scene_relations(arrays, scene.shapes, actions)  # A x B x BASIC_DIM
    a, b, _ = rel.shape
    key = rel[..., SURFACE].clamp(-1, FAR) - 10 * rel[..., FIRST_HIT]
    rank = torch.arange(b)
    key = key.masked_fill(rank == arrays.goal[0, 0], -30.0).masked_fill(rank == arrays.goal[0, 1], -20.0)
    k = min(NEAREST, b)
    order = key.topk(k, dim=-1, largest=False).indices  # A x k
    rel = fourier(rel.gather(1, order[..., None].expand(a, k, rel.shape[-1])))
    x = net.body_rel(rel)
    x += F.embedding(order, scene.token_in)
    x += scene.embedding_in
    per_body = _run(net.body, x)  # A x k x h
    at_goal = per_body[:, :2]  # slots 0 and 1 are the goal bodies; `forward` pads a missing one with zeros
    if k < 2:
        at_goal = torch.cat([at_goal, per_body.new_zeros(a, 2 - k, per_body.shape[-1])], 1)
    feats = [per_body.sum(1), per_body.amax(1), at_goal.flatten(1),
             (per_body * rel[..., FIRST_HIT:FIRST_HIT + 1]).sum(1), action_fourier(actions),
             scene.embedding.expand(a, -1), base[:, None] / 4]
    return base + _run(net.head, torch.cat(feats, -1))[:, 0]
