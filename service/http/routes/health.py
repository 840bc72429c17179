"""`GET /healthz` (alive), `GET /readyz` (pool warm, tasks and expert loaded), `GET /metrics`, `GET /limits`."""

from __future__ import annotations

from fastapi import APIRouter, Response

from service.http.deps import Runtime, RuntimeDep
from service.http.metrics import CONTENT_TYPE
from service.http.schemas import HealthOut, LimitsOut, ReadyOut, WorkerOut

router = APIRouter(tags=["health"])
NEEDS_DQN = ("dqn", "hybrid")  # default experts that need the learned model loaded


@router.api_route("/healthz", methods=["GET", "HEAD"], response_model=HealthOut, summary="Alive")
async def healthz() -> HealthOut:
    """200 while the process serves HTTP."""
    return HealthOut(status="ok")


def readiness(runtime: Runtime) -> ReadyOut:
    """Each check with its reason: pool warm, tasks loaded, default expert loaded in every worker."""
    stats = runtime.pool.stats()
    reasons: list[str] = []
    tasks = {name: len(env.task_ids()) for name, env in runtime.envs.items()}
    tasks_ok = runtime.load_error is None and all(tasks.get(n) for n in runtime.settings.env_names())
    if not tasks_ok:
        reasons.append(runtime.load_error or "tasks are still loading")
    pool_ok = stats.ready
    if stats.closing:
        reasons.append("shutting down")
    elif not pool_ok:
        waiting = [w for w in stats.workers if not w.ready]
        reasons.append(
            f"{len(waiting)} of {len(stats.workers)} workers not ready"
            + "".join(f"; slot {w.slot}: {w.last_error}" for w in waiting if w.last_error)
        )
    expert: dict[str, str] = {}
    for worker in stats.workers:
        for name, state in (worker.info.get("expert") or {}).items():
            expert.setdefault(name, state)
    expert_ok = True
    if runtime.settings.expert in NEEDS_DQN:
        state = expert.get("dqn")
        expert_ok = state == "ok"
        if not expert_ok:
            reasons.append(
                f"expert 'dqn' (VAORA_EXPERT={runtime.settings.expert}) not loaded: "
                f"{state or 'workers still starting'}"
            )
    # A worker past half its item deadline is stuck (stopped, or on a pathological item): the pool still
    # serves with the others, so that is degraded; with every worker stuck it is not ready.
    stuck_after = runtime.settings.item_timeout_s / 2
    stuck = [w for w in stats.workers if w.busy_s > stuck_after]
    for w in stuck:
        reasons.append(f"slot {w.slot} (pid {w.pid}) busy on one item for {w.busy_s:.0f} s "
                       f"(past half of VAORA_ITEM_TIMEOUT_S)")
    responsive = not stats.workers or len(stuck) < len(stats.workers)
    checks = {"pool": pool_ok, "tasks": tasks_ok, "expert": expert_ok, "workers_responsive": responsive}
    workers = [
        WorkerOut(
            slot=w.slot,
            pid=w.pid,
            ready=w.ready,
            busy=w.busy,
            items_done=w.items_done,
            last_error=w.last_error,
            busy_s=round(w.busy_s, 3),
            stuck=w.busy_s > stuck_after,
        )
        for w in stats.workers
    ]
    ready = all(checks.values())
    return ReadyOut(
        ready=ready,
        status="not_ready" if not ready else ("degraded" if stuck else "ok"),
        checks=checks,
        reasons=reasons,
        workers=workers,
        tasks=tasks,
        expert=expert,
        queued=stats.queued,
        in_flight=stats.in_flight,
    )


@router.api_route(
    "/readyz",
    methods=["GET", "HEAD"],  # load balancers probe with either
    response_model=ReadyOut,
    responses={503: {"model": ReadyOut, "description": "Not ready"}},
    summary="Ready: pool warm, tasks and expert loaded (503 with reasons otherwise)",
)
async def readyz(runtime: RuntimeDep, response: Response) -> ReadyOut:
    """200 when every check passes, else 503; the body says which and why."""
    ready = readiness(runtime)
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
    """Body bytes, items per request, completion characters, actions per `/dqn`... and the defaults
    (`expert`, `expert_split`, `reward`, `mc_k`, `mc_sigma`), for clients that size their batches."""
    return LimitsOut.model_validate(runtime.limits.to_dict())
