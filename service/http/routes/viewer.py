"""`GET /viewer`: the debugging page (plain HTML, one JS module, one stylesheet from `service/viewer/`).

The page speaks only the public API (`/tasks`, `/simulate`, `/simulate.gif`, `/reward`, `/dqn`,
`/readyz`); `/viewer/config.json` adds the few constants it cannot read from that API: the GIF's
frame stride per environment (to put an event's step on its frame), the reward presets, the expert
splits and envs, the tools, and the default weights and penalties (each line's points).
See docs/viewer.md.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import get_args

from fastapi import APIRouter, Response

from service.errors import ServiceError, item_error

router = APIRouter(tags=["viewer"], include_in_schema=False)
ASSETS = {  # the whole page; nothing else under service/viewer/ is served
    "viewer.js": "text/javascript; charset=utf-8",
    "viewer.css": "text/css; charset=utf-8",
}
EXPERTS = ("dqn", "mc", "hybrid")  # the experts `/dqn` answers for (schemas.DqnIn.expert)


@cache
def _asset(name: str) -> bytes:
    return resources.files("service").joinpath("viewer", name).read_bytes()


@router.get("/viewer", response_class=Response)
async def page() -> Response:
    """The page itself; its state lives in the URL's fragment, so every view has a permalink."""
    return Response(_asset("index.html"), media_type="text/html; charset=utf-8")


@router.get("/viewer/config.json")
async def config() -> dict[str, object]:
    """Constants of this server the page needs and the public API does not say."""
    import sim
    from service.http.schemas import RewardItemIn
    from service.http.schemas.requests import ExpertSplit
    from service.vaora import DEFAULT_CONFIG
    from service.vaora.presets import DEFAULT_PRESET, REWARD_PRESETS
    from service.work import EXPERT_ENVS
    from sim import render
    from sim.vtools import GIF_FRAME_EVERY as VTOOLS_FRAME_EVERY
    from sim.vtools.levels import TOOL_NAMES

    return {
        "envs": list(sim.names()),
        "gif": {
            "frame_ms": render.GIF_FRAME_MS,
            "frame_every": {"phyre": render.GIF_FRAME_EVERY, "vtools": VTOOLS_FRAME_EVERY},
        },
        "tools": {"vtools": list(TOOL_NAMES)},
        "presets": list(REWARD_PRESETS),
        "default_preset": DEFAULT_PRESET,
        "reward_field": "reward" in RewardItemIn.model_fields,  # /reward takes a preset per item
        "experts": list(EXPERTS),
        "expert_envs": list(EXPERT_ENVS),
        "expert_splits": list(get_args(ExpertSplit)),
        "weights": {
            "scene": DEFAULT_CONFIG.w_grounding,
            "collision": DEFAULT_CONFIG.w_collision,
            "placement": DEFAULT_CONFIG.w_placement,
        },
        "penalties": {
            "scene": DEFAULT_CONFIG.p_grounding,
            "collision": DEFAULT_CONFIG.p_collision,
            "placement": DEFAULT_CONFIG.p_placement,
        },
    }


@router.get("/viewer/{name}", response_class=Response)
async def asset(name: str) -> Response:
    """The page's script and stylesheet."""
    if name not in ASSETS:
        raise ServiceError(item_error("not_found", "path", f"no viewer asset {name[:64]!r}"))
    return Response(_asset(name), media_type=ASSETS[name], headers={"Cache-Control": "no-cache"})
