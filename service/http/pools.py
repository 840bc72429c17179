"""The worker pool the settings describe, built without the web framework (the batch commands use it too)."""

from __future__ import annotations

from service.pool.pool import WorkerPool
from service.pool.state import PoolConfig
from service.settings import Settings
from service.work import WorkerSpec, init_worker, pool_error, prepare_chunk, run_job


def build_pool(settings: Settings, expert: bool = True, tasks: bool = True) -> WorkerPool:
    """The worker pool the settings describe (not started); `expert=False` skips preloading the expert,
    `tasks=False` the envs' tasks (a batch job loads what its lines name, on first use)."""
    config = PoolConfig(
        workers=settings.workers,
        item_timeout_s=settings.item_timeout_s,
        start_timeout_s=settings.worker_start_timeout_s,
        queue_limit=settings.queue_limit,
        chunk_items=settings.chunk_items,
        max_rss_bytes=int(settings.worker_max_rss_mb * 1024 * 1024),
    )
    spec = worker_spec(settings, expert, tasks)
    if settings.backend == "ray":  # the same pool, its workers Ray actors on the cluster's CPUs
        from service.pool.ray_pool import RayPool

        actors = settings.workers if "workers" in settings.model_fields_set else None
        return RayPool(
            run_job, pool_error, config, init_worker, (spec,), prepare_chunk, settings.ray_address, actors
        )
    return WorkerPool(run_job, pool_error, config, init_worker, (spec,), prepare=prepare_chunk)


def worker_spec(settings: Settings, expert: bool = True, tasks: bool = True) -> WorkerSpec:
    """What each worker preloads, from the settings; `expert=False` skips the expert, `tasks=False` the tasks."""
    return WorkerSpec(
        envs=settings.env_names() if tasks else (), expert_split=settings.expert_split if expert else "",
        cache_size=settings.outcome_cache_size, cache_bytes=int(settings.cache_mb * 1024 * 1024),
        env_options=settings.env_options(),
    )
