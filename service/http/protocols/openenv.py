"""OpenEnv's wire protocol at the service's root: `/ws` (a session per socket), HTTP `/reset`, `/step`,
`/state` (the episode named by `episode_id`), `/health`, `/schema`, `/metadata` (docs/openenv.md).

Wire-compatible with openenv-core 0.3.0's `HTTPEnvServer` and driven by its `GenericEnvClient`; the
episode logic is `service.http.episodes`' (the `/feedback` path), this module only translates messages.
"""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response
from pydantic import BaseModel, Field
from starlette.routing import WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect, WebSocketState

from service.http import episodes
from service import logging as service_logging
from service.http.deps import RuntimeDep, read_body
from service.errors import RETRYABLE_CODES, ItemError, ServiceError, item_error
from service.http.middleware import bearer_ok, host_name
from service.http.routes.common import ERROR_RESPONSES
from service.http.routes.health import readiness
from service.http.schemas import ErrorEnvelope
from service.http.schemas.feedback import AttemptIn
from service.http.schemas.requests import StrictIn
from service.sessions import Episode, SessionError, SessionStore
from service.http.strict import validate

router = APIRouter(tags=["openenv"])
# openenv-core's WSErrorCode values (openenv/core/env_server/types.py), by our error code.
WS_CODE_OF = {"invalid_json": "INVALID_JSON", "capacity_reached": "CAPACITY_REACHED",
              "unknown_episode": "SESSION_ERROR", "episode_exists": "SESSION_ERROR",
              "episode_busy": "SESSION_ERROR", "episode_done": "SESSION_ERROR", "no_episode": "SESSION_ERROR",
              "unauthorized": "SESSION_ERROR", "invalid_host": "SESSION_ERROR"}
EXECUTION_CODES = RETRYABLE_CODES | {"internal", "expert_unavailable"}
POLICY_VIOLATION = 1008  # WebSocket close code (RFC 6455 7.4.1) after refusing a socket's host or key
METADATA = {
    "name": "vaora", "version": "0.1.0",
    "description": "Physics puzzles (PHYRE ball tier, Virtual Tools) for VLMs: reset on a task, attempt with a "
                   "completion or an action, read what the attempt did and the VAORA episode reward.",
    "author": "vaora-service", "documentation_url": None, "readme_content": None,
}

RESPONSES = {**ERROR_RESPONSES,
             409: {"model": ErrorEnvelope, "description": "The episode ended, or a step of it runs"}}


def _body(example: dict[str, Any], description: str) -> dict[str, Any]:
    """`openapi_extra` for a body read by hand (validated by `service.strict`, so unknown fields are
    named with the closest known one)."""
    return {"requestBody": {"required": False, "description": description, "content": {"application/json": {
        "schema": {"type": "object"}, "example": example}}}}


class StepIn(StrictIn):
    """`POST /step`: openenv-core's StepRequest plus the `episode_id` an HTTP client carries."""

    action: dict[str, Any]
    episode_id: Annotated[str, Field(min_length=1, max_length=255)] | None = None
    timeout_s: Annotated[float, Field(gt=0, le=3600)] | None = None
    request_id: Annotated[str, Field(max_length=255)] | None = None


class ObservationOut(BaseModel):
    """An observation: the prompt and initial image (reset) or the attempt's feedback (step)."""

    episode_id: str
    env: str
    task_id: str
    turn: int
    max_attempts: int
    prompt: str | None = None
    image: str | None = Field(None, description="the initial scene, 256x256 PNG base64 (reset only)")
    text: str | None = Field(None, description="the /feedback text of the attempt (step only)")
    frames: list[dict[str, Any]] = Field(default_factory=list, description="key frames {name, step, png}")
    status: str | None = None
    metadata: dict[str, Any] = Field(default_factory=dict, description="reward (the attempt's /reward "
                                     "breakdown), episode (the /feedback episode reward), outcome")


class StateOut(BaseModel):
    """The episode so far (`service.http.episodes.state`)."""

    episode_id: str
    step_count: int
    env: str
    task_id: str
    max_attempts: int
    attempts: list[dict[str, Any]]
    done: bool
    solved: bool
    reward: float | None


def observation(episode: Episode) -> dict[str, Any]:
    """openenv-core's `{observation, reward, done}` for the episode's latest step (or its start)."""
    last = episode.last
    obs: dict[str, Any] = {"episode_id": episode.id, "env": episode.spec.env, "task_id": episode.spec.task_id,
                           "turn": len(episode.attempts), "max_attempts": episode.spec.max_attempts}
    if last is None:
        obs.update(prompt=episode.prompt, image=episode.image, text=None, frames=[], status=None, metadata={})
    else:
        obs.update(prompt=None, image=None, text=last["text"], frames=last["frames"], status=last["status"],
                   metadata={"reward": last["reward"], "episode": last["episode"], "outcome": last["outcome"]})
    return {"observation": obs, "reward": episodes.episode_reward(episode), "done": episode.done}


def ws_error(error: ItemError, code: str | None = None) -> dict[str, Any]:
    """An error message: openenv-core's `{type: error, data: {message, code}}` plus our typed error."""
    if code is None:
        fallback = "EXECUTION_ERROR" if error.code in EXECUTION_CODES else "VALIDATION_ERROR"
        code = WS_CODE_OF.get(error.code, fallback)
    return {"type": "error", "data": {"message": error.message, "code": code, "error": error.to_dict(),
                                      "retryable": error.code in RETRYABLE_CODES}}


def _store(app: Any) -> SessionStore:
    return app.state.sessions


class _Socket:
    """One connection: the episode it plays (at most one at a time) and its message handler."""

    def __init__(self, runtime: Any, store: SessionStore) -> None:
        self.runtime, self.store, self.bound = runtime, store, None

    def _bound(self) -> str:
        if self.bound is None:
            raise SessionError(item_error("no_episode", "type", "type: send a reset first"))
        return self.bound

    async def handle(self, raw: str) -> dict[str, Any] | None:
        """The reply to one message (None for `close`)."""
        try:
            message = json.loads(raw)
        except ValueError as exc:
            return ws_error(item_error("invalid_json", "message", f"message: not JSON: {exc}"))
        if not isinstance(message, dict) or not set(message) <= {"type", "data"}:
            return ws_error(item_error("invalid", "message", 'message: an object {"type", "data"?}'))
        kind, data = message.get("type"), message.get("data", {})
        try:
            if kind == "reset":
                resuming = isinstance(data, dict) and data.get("episode_id") == self.bound
                if self.bound is not None and not resuming:
                    self.store.drop(self.bound)  # a new episode replaces this socket's last one
                    self.bound = None
                episode = await episodes.start(self.runtime, self.store, data)
                self.bound = episode.id
                return {"type": "observation", "data": observation(episode)}
            if kind == "step":
                episode = await episodes.attempt(self.runtime, self.store, self._bound(), data)
                return {"type": "observation", "data": observation(episode)}
            if kind == "state":
                return {"type": "state", "data": episodes.state(self.store.get(self._bound()))}
            if kind == "close":
                if self.bound is not None:
                    self.store.drop(self.bound)
                return None
        except SessionError as exc:
            return ws_error(exc.error)
        hint = "MCP is served at /mcp (streamable HTTP)" if kind == "mcp" else "known: reset, step, state, close"
        unknown = item_error("invalid", "type", f"type: {str(kind)[:32]!r} unknown; {hint}")
        return ws_error(unknown, "UNKNOWN_TYPE")


def _refusal(websocket: WebSocket) -> ItemError | None:
    """The edge's host and bearer checks, for a socket (the HTTP middleware does not see sockets)."""
    settings = websocket.app.state.runtime.settings
    headers = {k.lower(): v for k, v in websocket.scope.get("headers") or ()}
    hosts = settings.host_allow_list()
    if hosts is not None and host_name(headers) not in hosts:
        return item_error("invalid_host", "host", f"host: {host_name(headers)[:64]!r} is not served "
                          f"(VAORA_ALLOWED_HOSTS)")
    keys = tuple(key.encode() for key in settings.api_keys())
    if keys and not bearer_ok(headers, keys):
        return item_error("unauthorized", "authorization",
                          "authorization: send 'Authorization: Bearer <key>' (VAORA_API_KEY)")
    return None


async def websocket_endpoint(websocket: WebSocket) -> None:
    """`/ws`: every error is a typed message on a socket that stays open; a socket that drops keeps its
    episode stored (resume it with `reset(episode_id=..., resume=True)`) until it idles out."""
    await websocket.accept()
    refusal = _refusal(websocket)
    if refusal is not None:
        await websocket.send_text(json.dumps(ws_error(refusal)))
        await websocket.close(POLICY_VIOLATION)
        return
    session = _Socket(websocket.app.state.runtime, _store(websocket.app))
    log = service_logging.get_logger()
    try:
        while True:
            raw = await websocket.receive_text()
            try:
                reply = await session.handle(raw)
            except Exception:  # a genuine bug: logged, answered, the socket stays usable
                log.exception("openenv message failed")
                reply = ws_error(item_error("internal", "message", "internal error (logged)"))
            if reply is None:
                break
            await websocket.send_text(json.dumps(reply))
    except WebSocketDisconnect:
        return
    if websocket.client_state is WebSocketState.CONNECTED:
        await websocket.close()


WEBSOCKET_ROUTES = (WebSocketRoute("/ws", websocket_endpoint),)


async def _json_body(request: Request) -> Any:
    raw = await read_body(request)
    if not raw.strip():
        return {}
    try:
        return json.loads(raw)
    except ValueError as exc:
        raise ServiceError(item_error("invalid_json", "body", f"body is not valid JSON: {exc}")) from None


def _http(exc: SessionError) -> ServiceError:
    return ServiceError(exc.error)


@router.post("/reset", summary="OpenEnv: start an episode (named task, or a random one of a split)",
             responses=RESPONSES,
             openapi_extra=_body({"task_id": "00006:166", "expert": "sim", "max_attempts": 3},
                                 "service.http.episodes.EpisodeIn (docs/openenv.md)"))
async def reset(request: Request, runtime: RuntimeDep) -> dict[str, Any]:
    """`{env?, task_id? | split?, seed?, max_attempts?, expert?, reward?, ...}` -> `{observation, reward,
    done}`; the observation's `episode_id` names the episode for `/step` and `/state`."""
    try:
        episode = await episodes.start(runtime, _store(request.app), await _json_body(request))
    except SessionError as exc:
        raise _http(exc) from None
    return observation(episode)


@router.post("/step", summary="OpenEnv: one attempt of the episode `episode_id`", responses=RESPONSES,
             openapi_extra=_body({"episode_id": "<from /reset>",
                                  "action": {"completion": "<action>[51, 39, 23]</action>"}},
                                 "StepIn: openenv-core's StepRequest plus episode_id"))
async def step(request: Request, runtime: RuntimeDep) -> dict[str, Any]:
    """`{action: {completion} | {action, action_space?, tool?}, episode_id, timeout_s?}` -> `{observation,
    reward, done}`."""
    item = validate(StepIn, await _json_body(request))
    if isinstance(item, ItemError):
        raise ServiceError(item)
    if item.episode_id is None:
        raise ServiceError(item_error("invalid", "episode_id", "episode_id: required over HTTP (the id /reset "
                                      "returned; /ws keeps it for you)"))
    try:
        episode = await episodes.attempt(runtime, _store(request.app), item.episode_id, item.action,
                                         item.timeout_s)
    except SessionError as exc:
        raise _http(exc) from None
    return observation(episode)


@router.get("/state", summary="OpenEnv: the episode `episode_id` so far", responses=RESPONSES)
async def get_state(request: Request, episode_id: str | None = Query(None, max_length=255)) -> dict[str, Any]:
    """The task, settings, attempts, rewards and `done` of the episode."""
    if episode_id is None:
        raise ServiceError(item_error("invalid", "episode_id", "episode_id: required over HTTP"))
    try:
        return episodes.state(_store(request.app).get(episode_id))
    except SessionError as exc:
        raise _http(exc) from None


@router.get("/health", summary="OpenEnv: healthy (ready), degraded, or unhealthy (503)",
            responses={503: {"description": "Not ready: `{\"status\": \"unhealthy\"}`"}})
async def health(runtime: RuntimeDep, response: Response) -> dict[str, str]:
    """`/readyz` in OpenEnv's words."""
    ready = readiness(runtime)
    if not ready.ready:
        response.status_code = 503
        return {"status": "unhealthy"}
    return {"status": "healthy" if ready.status == "ok" else "degraded"}


@router.get("/schema", summary="OpenEnv: JSON schemas of the action, the observation and the state")
async def schema() -> dict[str, Any]:
    """The step action is a `/feedback` attempt."""
    return {"action": AttemptIn.model_json_schema(), "observation": ObservationOut.model_json_schema(),
            "state": StateOut.model_json_schema()}


@router.get("/metadata", summary="OpenEnv: the environment's name and description")
async def metadata() -> dict[str, Any]:
    """Name, description, version."""
    return METADATA
