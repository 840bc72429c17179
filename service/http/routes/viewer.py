"""`GET /viewer`: the debugging page (plain HTML, native ES modules, one stylesheet from `service/viewer/`).

The page speaks only the public API (`/tasks`, `/simulate`, `/simulate.gif`, `/reward`, `/dqn`,
`/readyz`); `/viewer/config.json` adds the few constants it cannot read from that API: the GIF's
frame stride per environment (to put an event's step on its frame), the reward presets, the expert
splits and envs, the tools, and the default weights and penalties (each line's points).
See docs/viewer.md.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from fastapi import APIRouter, Response

from service.errors import ServiceError, item_error

router = APIRouter(tags=["viewer"], include_in_schema=False)
# The whole page; nothing else under service/viewer/ is served. viewer.js is the app; it imports the
# others (no build step: the browser loads each module as it is).
MODULES = ("viewer.js", "api.js", "pane.js", "placement.js", "playback.js", "verdicts.js", "draw.js", "util.js")
ASSETS = {**{name: "text/javascript; charset=utf-8" for name in MODULES}, "viewer.css": "text/css; charset=utf-8"}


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
    from service.http.schemas import RewardItemIn
    from service.registry import catalog, experts
    from service.vaora import DEFAULT_CONFIG
    from sim import render
    from sim.vtools import GIF_FRAME_EVERY as VTOOLS_FRAME_EVERY
    from sim.vtools.levels import TOOL_NAMES

    registry = catalog()
    return {
        "envs": registry["envs"],
        "gif": {
            "frame_ms": render.GIF_FRAME_MS,
            "frame_every": {"phyre": render.GIF_FRAME_EVERY, "vtools": VTOOLS_FRAME_EVERY},
        },
        "tools": {"vtools": list(TOOL_NAMES)},
        "presets": registry["presets"],
        "default_preset": registry["default_preset"],
        "reward_field": "reward" in RewardItemIn.model_fields,  # /reward takes a preset per item
        "experts": list(experts.model_names()),  # the ones `/dqn` answers for
        "learned_expert": experts.LEARNED,  # asked once per split
        "reward_experts": list(experts.names()),  # what `/reward` takes
        "expert_envs": list(experts.get(experts.LEARNED).envs or ()),
        "expert_splits": registry["expert_split_names"],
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
