"""`GET /healthz` (alive), `GET /readyz` (pool warm, tasks and expert loaded), `GET /metrics`, `GET /limits`."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from service.http.deps import Runtime, RuntimeDep
from service.http.metrics import CONTENT_TYPE
from service.http.middleware import bearer_ok  # one constant-time check for every route
from service.http.schemas import HealthOut, LimitsOut, ReadyOut, WorkerOut
from service.pool.state import STUCK_FRACTION
from service.registry import catalog, experts
from service.registry.experts import LEARNED

router = APIRouter(tags=["health"])


@router.api_route("/healthz", methods=["GET", "HEAD"], response_model=HealthOut, summary="Alive")
async def healthz() -> HealthOut:
    """200 while the process serves HTTP."""
    return HealthOut(status="ok")


def engines_of(runtime: Runtime) -> dict[str, str]:
    """The physics engine each served env runs on (the server's envs are built as the workers' are)."""
    return {name: str(getattr(env, "engine_name", "") or "") for name, env in runtime.envs.items()}


def readiness(runtime: Runtime, detail: bool = True) -> ReadyOut:
    """Each check with its reason; ready while at least one worker serves.

    200 (`ok`) with every worker preloaded and responsive; 200 `degraded` (a reason says why) while some
    respawn or are stuck but another serves, so a load balancer keeps the replica; 503 (`not_ready`) only
    when no worker can serve, the tasks or the default expert are not loaded, or the pool is closing.
    Without `detail` the body omits worker PIDs and error text (they help an attacker, not a balancer).
    """
    stats = runtime.pool.stats()
    reasons: list[str] = []
    tasks = {name: len(env.task_ids()) for name, env in runtime.envs.items()}
    tasks_ok = runtime.load_error is None and all(tasks.get(n) for n in runtime.settings.env_names())
    if not tasks_ok:
        reasons.append((runtime.load_error if detail else None) or "tasks are still loading")
    pool_ok = stats.ready
    if stats.closing:
        reasons.append("shutting down")
    elif not pool_ok:
        waiting = [w for w in stats.workers if not w.ready]
        reasons.append(
            f"{len(waiting)} of {len(stats.workers)} workers not ready (starting or respawning)"
            + "".join(f"; slot {w.slot}: {w.last_error}" for w in waiting if w.last_error and detail)
        )
    expert: dict[str, str] = {}
    for worker in stats.workers:
        for name, state in (worker.info.get("expert") or {}).items():
            expert.setdefault(name, state)
    expert_ok = True
    if experts.get(runtime.settings.expert).learned:  # the default expert needs the learned model loaded
        state = expert.get(LEARNED)
        expert_ok = state == "ok"
        if not expert_ok:
            reasons.append(
                f"expert {LEARNED!r} (VAORA_EXPERT={runtime.settings.expert}) not loaded: "
                f"{(state if detail else 'not loaded') if state else 'workers still starting'}"
            )
    if not detail:
        expert = {name: "ok" if state == "ok" else "not_loaded" for name, state in expert.items()}
    # A stuck worker (past half its item deadline: stopped, or on a pathological item) has handed its
    # unstarted items to the others, which still serve: degraded; with every worker stuck, not ready.
    stuck_after = runtime.settings.item_timeout_s * STUCK_FRACTION
    stuck = [w for w in stats.workers if w.busy_s > stuck_after]
    for w in stuck:
        who = f"slot {w.slot} (pid {w.pid})" if detail else f"slot {w.slot}"
        reasons.append(f"{who} busy on one item for {w.busy_s:.0f} s (past half of VAORA_ITEM_TIMEOUT_S)")
    serving = [w for w in stats.workers if w.ready and w.busy_s <= stuck_after]
    responsive = not stats.workers or len(stuck) < len(stats.workers)
    checks = {"pool": pool_ok, "tasks": tasks_ok, "expert": expert_ok, "workers_responsive": responsive,
              "serving": bool(serving) and not stats.closing}
    workers = [
        WorkerOut(
            slot=w.slot,
            pid=w.pid if detail else None,
            ready=w.ready,
            busy=w.busy,
            items_done=w.items_done,
            last_error=w.last_error if detail else None,
            busy_s=round(w.busy_s, 3),
            stuck=w.busy_s > stuck_after,
        )
        for w in stats.workers
    ]
    ready = checks["serving"] and tasks_ok and expert_ok
    return ReadyOut(
        ready=ready,
        status="not_ready" if not ready else ("ok" if all(checks.values()) else "degraded"),
        checks=checks,
        reasons=reasons,
        workers=workers,
        tasks=tasks,
        engines=engines_of(runtime),
        expert=expert,
        queued=stats.queued,
        in_flight=stats.in_flight,
    )


@router.api_route(
    "/readyz",
    methods=["GET", "HEAD"],  # load balancers probe with either
    response_model=ReadyOut,
    responses={503: {"model": ReadyOut, "description": "Not ready"}},
    summary="Ready: a worker serves, tasks and expert loaded (503 with reasons otherwise)",
)
async def readyz(runtime: RuntimeDep, request: Request, response: Response) -> ReadyOut:
    """200 while a worker serves (`degraded` says why not all do), else 503; the body says which and why.

    Worker PIDs and error text are shown to a caller with a valid key; with no key set, only when
    `VAORA_READYZ_DETAIL` says so (a debugging server).
    """
    keys = tuple(key.encode() for key in runtime.settings.api_keys())
    detail = bearer_ok(dict(request.scope["headers"]), keys) if keys else runtime.settings.readyz_detail
    ready = readiness(runtime, detail)
    if not ready.ready:
        response.status_code = 503
    return ready


@router.get(
    "/metrics",
    response_class=Response,
    summary="Prometheus metrics",
    responses={200: {"content": {CONTENT_TYPE: {}}}},
)
async def metrics(runtime: RuntimeDep) -> Response:
    """Requests, latency histograms, queue depth, rollouts, per-status counts, worker restarts."""
    return Response(runtime.metrics.render(), media_type=CONTENT_TYPE)


@router.get("/limits", response_model=LimitsOut, summary="The server's request limits, named as its settings")
async def limits(runtime: RuntimeDep) -> LimitsOut:
    """Body bytes, items per request, completion characters, actions per `/dqn`... the defaults
    (`expert`, `expert_split`, `reward`, `mc_k`, `mc_sigma`), for clients that size their batches, and
    every registered choice (`experts`, `expert_splits`, `presets`, `envs`), so a client need not type them."""
    return LimitsOut.model_validate({**runtime.limits.to_dict(), **catalog()})
