"""Prometheus metrics: requests, latency, items by result, rollouts, and the pool's live state."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.registry import Collector

from service.errors import ItemError
from service.pool.state import PoolStats

CONTENT_TYPE = "text/plain; version=0.0.4; charset=utf-8"
# Latency buckets (s): one rollout is ~3 ms, a 512-completion batch ~1 s, a deadline up to 30 s.
LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 1.5, 2.5, 5.0, 10.0, 30.0, 60.0)
# How late the event loop's lag probe woke (s): a healthy loop is under a few ms; 50 ms is a stall a
# health check notices, 1 s one that times it out.
LAG_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5)
LAG_PROBE_S = 0.05  # the probe sleeps this long between measurements


class _PoolCollector(Collector):
    def __init__(self, stats: Callable[[], PoolStats]) -> None:
        self._stats = stats

    def collect(self) -> Iterator[Any]:
        stats = self._stats()
        yield GaugeMetricFamily(
            "vaora_queue_depth", "Items accepted and waiting for a worker", value=stats.queued
        )
        yield GaugeMetricFamily("vaora_items_in_flight", "Items running in workers", value=stats.in_flight)
        yield GaugeMetricFamily("vaora_workers", "Worker slots", value=len(stats.workers))
        yield GaugeMetricFamily(
            "vaora_workers_ready", "Workers preloaded and alive", value=sum(w.ready for w in stats.workers)
        )
        restarts = CounterMetricFamily(
            "vaora_worker_restarts", "Workers replaced, by reason", labels=["reason"]
        )
        for reason, count in sorted(stats.restarts.items()):
            restarts.add_metric([reason], count)
        yield restarts


class Metrics:
    """The service's metrics on their own registry (so several apps in one process do not clash)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "vaora_requests", "HTTP requests", ["route", "method", "status"], registry=self.registry
        )
        self.latency = Histogram(
            "vaora_request_seconds",
            "HTTP request latency",
            ["route"],
            buckets=LATENCY_BUCKETS,
            registry=self.registry,
        )
        self.items = Counter(
            "vaora_items",
            "Items answered, by kind and result code",
            ["kind", "result"],
            registry=self.registry,
        )
        self.rollouts = Counter("vaora_rollouts", "Simulator rollouts run", registry=self.registry)
        self.cache_hits = Counter(
            "vaora_outcome_cache_hits", "Outcomes served from a worker's cache", registry=self.registry
        )
        self.loop_lag = Histogram(
            "vaora_event_loop_lag_seconds",
            "How late the event loop ran a timer (a stall holds up every request)",
            buckets=LAG_BUCKETS, registry=self.registry,
        )

    async def watch_loop(self, period_s: float = LAG_PROBE_S) -> None:
        """Measure the event loop's lag until cancelled: sleep `period_s`, observe how late the wake was."""
        loop = asyncio.get_running_loop()
        while True:
            due = loop.time() + period_s
            await asyncio.sleep(period_s)
            self.loop_lag.observe(max(0.0, loop.time() - due))

    def engines(self, engines: dict[str, str]) -> None:
        """Export the physics engine of each env (`vaora_engine_info{env, engine} 1`)."""
        info = Gauge("vaora_engine_info", "The physics engine an env runs on (value 1)", ["env", "engine"],
                     registry=self.registry)
        for env, engine in sorted(engines.items()):
            info.labels(env, engine).set(1)

    def watch_pool(self, stats: Callable[[], PoolStats]) -> None:
        """Export the pool's queue depth, workers and restarts at scrape time."""
        self.registry.register(_PoolCollector(stats))

    def observe_request(self, route: str, method: str, status: int, seconds: float) -> None:
        """Count one HTTP request."""
        self.requests.labels(route, method, str(status)).inc()
        self.latency.labels(route).observe(seconds)

    def observe_results(self, jobs: Sequence[Any], results: Sequence[Any]) -> None:
        """Count items by kind and result, and the rollouts and cache hits they cost."""
        counts: dict[tuple[str, str], int] = {}
        rollouts = hits = 0
        for job, result in zip(jobs, results, strict=True):
            code = result.code if isinstance(result, ItemError) else "ok"
            counts[(job.kind, code)] = counts.get((job.kind, code), 0) + 1
            rollouts += getattr(result, "rollouts", 0)
            hits += getattr(result, "cache_hits", 0)
        for (kind, code), n in counts.items():
            self.items.labels(kind, code).inc(n)
        if rollouts:
            self.rollouts.inc(rollouts)
        if hits:
            self.cache_hits.inc(hits)

    def render(self) -> bytes:
        """The exposition text."""
        return generate_latest(self.registry)
