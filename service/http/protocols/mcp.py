"""MCP tools at `/mcp` (streamable HTTP, the `mcp` SDK's MCPServer): list_tasks, get_task, simulate,
attempt, reward (docs/mcp.md).

Each tool is one of the HTTP routes' paths: `simulate` and `reward` decode their arguments as a
`/simulate` and a `/reward` item, `attempt` plays a stored episode (`service.http.episodes`, the `/feedback`
path). A failure is the tool's error result (`isError`), its text the typed error as JSON.
"""

from __future__ import annotations

import base64
import json
import logging
from typing import Annotated, Any, Literal

from mcp.server.mcpserver import MCPServer
from mcp.server.mcpserver.exceptions import ToolError
from mcp.server.mcpserver.utilities.types import Image
from mcp.server.transport_security import TransportSecuritySettings
from mcp_types import TextContent
from pydantic import Field

from service.http import episodes
from service.http.edge import decode
from service.errors import ItemError
from service.http.routes.common import run_items
from service.sessions import Episode, SessionError
from service.work import RenderJob

MCP_PATH = "/mcp"
PAGE = 1000  # list_tasks answers at most this many ids per call (PHYRE has 2,500)
TaskIdArg = Annotated[str, Field(min_length=1, max_length=128, description="e.g. '00000:000' (PHYRE)")]
EnvArg = Annotated[str, Field(min_length=1, max_length=64, description="'phyre' or 'vtools'")]
ToolArg = Annotated[str | None, Field(max_length=64, description="Virtual Tools tool (obj1..obj3)")]
ExpertArg = Literal["dqn", "mc", "hybrid", "sim", "none"] | None
ActionArg = Annotated[list[float] | None, Field(max_length=8, description="[x, y, r] pixels (PHYRE) or [x, y]")]


def _fail(error: ItemError) -> ToolError:
    return ToolError(json.dumps({"error": error.to_dict()}))


def _text(value: Any) -> TextContent:
    return TextContent(type="text", text=json.dumps(value))


def _args(**given: Any) -> dict[str, Any]:
    return {key: value for key, value in given.items() if value is not None}


def _quiet_server() -> MCPServer:
    """The MCPServer, without the root-logger handler its constructor installs (`logging.basicConfig` with
    a rich handler): the service's logs stay its own JSON lines (`service.logging`)."""
    root = logging.getLogger()
    guard = logging.NullHandler()
    root.addHandler(guard)  # basicConfig does nothing while the root logger has a handler
    try:
        return MCPServer("vaora", instructions="Physics puzzles for VLMs: get_task shows a scene and its "
                         "prompt; attempt plays it (feedback after each attempt); reward scores a completion.")
    finally:
        root.removeHandler(guard)


def build_mcp(app: Any) -> MCPServer:
    """The MCP server whose tools run on `app`'s runtime and session store."""
    server = _quiet_server()

    async def one(kind: str, body: dict[str, Any]) -> Any:
        runtime = app.state.runtime
        decoded = decode(kind, json.dumps(body).encode(), runtime.limits)
        if isinstance(decoded, ItemError):
            raise _fail(decoded)
        (result,) = await run_items(runtime, decoded)
        if isinstance(result, ItemError):
            raise _fail(result)
        return result.data

    @server.tool()
    async def list_tasks(env: EnvArg = "phyre", split: Annotated[str | None, Field(max_length=64)] = None,
                         offset: Annotated[int, Field(ge=0)] = 0,
                         limit: Annotated[int, Field(ge=1, le=PAGE)] = 100) -> str:
        """Task ids of an environment (or of one split, e.g. 'cross1-test'), a page at a time."""
        try:
            env_obj = episodes.served_env(app.state.runtime, env)
            ids = episodes.sim_call(env_obj.task_ids, split)
        except SessionError as exc:
            raise _fail(exc.error) from None
        return json.dumps({"env": env, "split": split, "count": len(ids), "offset": offset,
                           "task_ids": list(ids[offset: offset + limit]), "splits": list(env_obj.splits())})

    @server.tool(structured_output=False)  # text and image content, not one JSON value
    async def get_task(task_id: TaskIdArg, env: EnvArg = "phyre", tool: ToolArg = None) -> list[Any]:
        """The task's prompt (text) and its initial scene (256x256 PNG image)."""
        runtime = app.state.runtime
        try:
            prompt = episodes.sim_call(episodes.served_env(runtime, env).prompt, task_id, tool)
        except SessionError as exc:
            raise _fail(exc.error) from None
        (png,) = await run_items(runtime, _render(env, task_id))
        if isinstance(png, ItemError):
            raise _fail(png)
        return [TextContent(type="text", text=prompt), Image(data=png.value, format="png")]

    @server.tool()
    async def simulate(task_id: TaskIdArg, action: Annotated[list[float], Field(min_length=1, max_length=8)],
                       env: EnvArg = "phyre", action_space: Annotated[str | None, Field(max_length=64)] = None,
                       tool: ToolArg = None) -> str:
        """Run one action (as /simulate): status, first collision, chain event, where it was placed."""
        return json.dumps(await one("simulate", _args(env=env, task_id=task_id, action=action,
                                                      action_space=action_space, tool=tool)))

    @server.tool()
    async def reward(task_id: TaskIdArg, completion: Annotated[str, Field(max_length=1_000_000)],
                     env: EnvArg = "phyre", expert: ExpertArg = None,
                     reward: Annotated[str | None, Field(max_length=64, description="reward preset")] = None,
                     tool: ToolArg = None) -> str:
        """Score one completion (as /reward): the breakdown and its GDPO components."""
        return json.dumps(await one("reward", _args(env=env, task_id=task_id, completion=completion,
                                                    expert=expert, reward=reward, tool=tool)))

    @server.tool(structured_output=False)
    async def attempt(
        episode_id: Annotated[str | None, Field(max_length=255, description="omit to start an episode")] = None,
        task_id: Annotated[str | None, Field(max_length=128, description="the new episode's task")] = None,
        env: Annotated[str | None, Field(max_length=64)] = None,
        completion: Annotated[str | None, Field(max_length=1_000_000)] = None,
        action: ActionArg = None, action_space: Annotated[str | None, Field(max_length=64)] = None,
        tool: ToolArg = None, max_attempts: Annotated[int | None, Field(ge=1, le=16)] = None,
        expert: ExpertArg = None, reward: Annotated[str | None, Field(max_length=64)] = None,
    ) -> list[Any]:
        """One attempt (a completion, or a bare action) within an episode: what it did (text, key frames),
        its reward, the episode reward so far and whether the episode is done. Without episode_id a new
        episode starts on task_id; pass the returned episode_id to continue it."""
        runtime, store = app.state.runtime, app.state.sessions
        try:
            if episode_id is None:
                start = _args(env=env, task_id=task_id, max_attempts=max_attempts, expert=expert, reward=reward)
                episode_id = (await episodes.start(runtime, store, start)).id
            elif any(v is not None for v in (task_id, env, max_attempts, expert, reward)):
                raise ToolError(json.dumps({"error": {"code": "invalid", "field": "episode_id", "status": 422,
                                "message": "episode_id: continues an episode; task_id, env, max_attempts, "
                                           "expert and reward only start one"}}))
            episode = await episodes.attempt(runtime, store, episode_id, _args(
                completion=completion, action=action, action_space=action_space, tool=tool))
        except SessionError as exc:
            raise _fail(exc.error) from None
        return _attempt_content(episode)

    return server


def _render(env: str, task_id: str) -> Any:
    from service.http.edge.types import Decoded

    return Decoded(False, (RenderJob(env, task_id, "png"),))


def _attempt_content(episode: Episode) -> list[Any]:
    last = episode.last or {}
    summary = {"episode_id": episode.id, "turn": len(episode.attempts), "done": episode.done,
               "solved": episode.solved, "status": last.get("status"),
               "episode_reward": episodes.episode_reward(episode), "episode": last.get("episode"),
               "reward": last.get("reward")}
    frames = [Image(data=base64.b64decode(f["png"]), format="png") for f in last.get("frames", [])]
    return [TextContent(type="text", text=last.get("text", "")), _text(summary), *frames]


def mcp_app(server: MCPServer) -> Any:
    """The streamable-HTTP Starlette app of `server` (its route is `MCP_PATH`).

    The edge middleware already checks Host (VAORA_ALLOWED_HOSTS) and the bearer key, so the SDK's own
    DNS-rebinding check is off rather than a second, differently configured allow-list.
    """
    return server.streamable_http_app(
        streamable_http_path=MCP_PATH,
        transport_security=TransportSecuritySettings(enable_dns_rebinding_protection=False))
