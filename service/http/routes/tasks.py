"""`GET /tasks`, `/tasks/{env}/{task_id}`, its `image.png` and its `prompt`."""

from __future__ import annotations

import asyncio
from typing import Any

from fastapi import APIRouter, Query, Response

from service.errors import ServiceError, from_sim_error, item_error
from service.http.deps import Runtime, RuntimeDep
from service.http.routes.common import ERROR_RESPONSES, only, run_priced
from service.http.schemas import PromptOut, TaskListOut, TaskOut
from service.work import RenderJob

router = APIRouter(tags=["tasks"])


async def _env(runtime: Runtime, name: str) -> Any:
    """A loaded environment; a registered one not preloaded (VAORA_ENVS) is loaded now, off the loop."""
    env = runtime.envs.get(name)
    if env is None:
        import sim

        if name not in sim.names():
            raise ServiceError(
                item_error(
                    "unknown_env", "env", f"unknown env {name[:64]!r}; known: {', '.join(sim.names())}"
                )
            )
        env = await asyncio.to_thread(_call, sim.get, name)
        runtime.envs[name] = env
    return env


def _call(fn: Any, *args: Any) -> Any:
    from sim.errors import SimError

    try:
        return fn(*args)
    except SimError as exc:
        raise ServiceError(from_sim_error(exc)) from None


def _split_message(split: str, splits: tuple[str, ...]) -> str:
    sides = [name for name in (f"{split}-train", f"{split}-test") if name in splits]
    if sides:
        return f"split: {split[:64]!r} has two sides, say which: {' or '.join(sides)}"
    return f"split: unknown {split[:64]!r}; known: {', '.join(splits)}"


def _links(env: str, task_id: str) -> tuple[str, str]:
    return f"/tasks/{env}/{task_id}/image.png", f"/tasks/{env}/{task_id}/prompt"


@router.get("/tasks", response_model=TaskListOut, responses=ERROR_RESPONSES, summary="Task ids of an env")
async def list_tasks(
    runtime: RuntimeDep,
    env: str = Query("phyre", max_length=64),
    split: str | None = Query(None, max_length=64, examples=["cross1-test"]),
) -> TaskListOut:
    """All task ids of `env`, or of one `split` (the list `splits` names them).

    A paper split has two sides here: `cross1` alone is refused (422) with `cross1-train` and
    `cross1-test` named, since either could be meant.
    """
    environment = await _env(runtime, env)
    splits = tuple(environment.splits())
    if split is not None and split not in splits:
        raise ServiceError(item_error("unknown_split", "split", _split_message(split, splits)))
    ids = _call(environment.task_ids, split)
    return TaskListOut(
        env=env, split=split, splits=list(environment.splits()), count=len(ids), task_ids=list(ids)
    )


@router.get(
    "/tasks/{env}/{task_id}",
    response_model=TaskOut,
    responses=ERROR_RESPONSES,
    summary="One task: objects (image pixels), goal, description",
)
async def get_task(env: str, task_id: str, runtime: RuntimeDep) -> TaskOut:
    """Objects as in an outcome (name, centre, size, bbox, 3x3 label), the goal pair, the description."""
    from sim.events import scene_objects

    environment = await _env(runtime, env)
    scene = _call(environment.scene, task_id)
    names = {body.index: body.name for body in scene.bodies}
    objects = [
        {
            "name": o.name,
            "x": o.x,
            "y": o.y,
            "size": o.size,
            "bbox": list(o.bbox),
            "label": o.label,
            "index": o.index,
        }
        for o in scene_objects(scene)
    ]
    goal = {
        "body1": scene.goal.body1,
        "body2": scene.goal.body2,
        "relation": scene.goal.relation,
        "object1": names.get(scene.goal.body1),
        "object2": names.get(scene.goal.body2),
    }
    image, prompt = _links(env, task_id)
    # An environment whose tasks are questions (CRAFT) serves each one's text, category and answer.
    task_info = getattr(environment, "task_info", None)
    tools = _call(environment.tools, task_id) if hasattr(environment, "tools") else None
    return TaskOut(
        tools=None if tools is None else [{"name": name, "shape": shape} for name, shape in tools.items()],
        default_tool=None if not tools else next(iter(tools)),
        env=env,
        task_id=task_id,
        description=scene.description,
        goal=goal,
        objects=objects,
        action_spaces=list(environment.action_spaces),
        image=image,
        prompt=prompt,
        question=None if task_info is None else _call(task_info, task_id),
    )


@router.get(
    "/tasks/{env}/{task_id}/image.png",
    response_class=Response,
    responses={200: {"content": {"image/png": {}}}, **ERROR_RESPONSES},
    summary="The initial scene as the VLM sees it (256x256 PNG)",
)
async def task_image(env: str, task_id: str, runtime: RuntimeDep) -> Response:
    """The PNG, rendered in a worker."""
    _call((await _env(runtime, env)).scene, task_id)
    job = RenderJob(env, task_id, "png")
    png = only(await run_priced(runtime, [job]))
    return Response(png, media_type="image/png", headers={"Cache-Control": "public, max-age=86400"})


@router.get(
    "/tasks/{env}/{task_id}/prompt",
    response_model=PromptOut,
    responses=ERROR_RESPONSES,
    summary="The appendix prompt for the task's environment",
)
async def task_prompt(
    env: str, task_id: str, runtime: RuntimeDep, tool: str | None = Query(None, max_length=64)
) -> PromptOut:
    """The prompt text; `<image>` marks where the scene image (`image`) goes. Virtual Tools: the prompt
    describes one tool's shape, `tool` (default: the task's `default_tool`, obj1)."""
    environment = await _env(runtime, env)
    text = _call(environment.prompt, task_id, tool)
    if tool is None and hasattr(environment, "tools"):
        tool = next(iter(_call(environment.tools, task_id)))
    image, _ = _links(env, task_id)
    return PromptOut(env=env, task_id=task_id, prompt=text, image=image, image_url=image, tool=tool)
