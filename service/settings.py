"""The service's configuration: one `BaseSettings` (flags and `VAORA_` environment variables)."""

from __future__ import annotations

import math
import os
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

import sim
from service.registry import experts
from service.registry.splits import EXPERT_SPLITS
from service.vaora.presets import DEFAULT_PRESET, REWARD_PRESETS
from sim.vtools.levels import DEFAULT_LEVELS

# The names each setting takes, from their registries (read once, when this module is imported).
ExpertName = Literal[experts.names()]  # type: ignore[valid-type]
ExpertSplitName = Literal[EXPERT_SPLITS]  # type: ignore[valid-type]
RewardName = Literal[REWARD_PRESETS]  # type: ignore[valid-type]
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
CGROUP_ROOT = Path("/sys/fs/cgroup")
# A GRPO step is a few hundred completions (64 prompts x 8 samples = 512); 4096 leaves
# room for a large step in one call while bounding one request's memory.
DEFAULT_MAX_BATCH_ITEMS = 4096
# A completion of up to a million characters is read (the parser is linear in it); longer text is
# refused loudly rather than scored cut.
DEFAULT_MAX_COMPLETION_CHARS = 1_000_000
# 16 MiB covers a 512-completion step with 4 KB completions 8x, and one item at the completion limit
# (1,000,000 characters are at most 4 MB of UTF-8, 6 MB as JSON \u escapes) with room to spare.
DEFAULT_MAX_BODY_BYTES = 16 * 1024 * 1024
# ~3 ms per rollout (benchmarks/speed_phyre.py): 4096 queued items are ~6 s of work on 2 cores, so a
# client is told 429 + Retry-After rather than waiting past a typical 10-30 s client timeout.
DEFAULT_QUEUE_LIMIT = 4096


def cgroup_cpus(root: Path = CGROUP_ROOT) -> float | None:
    """The CPU quota of this process's cgroup in cores (v2 `cpu.max`, v1 `cpu.cfs_quota_us`), or None."""
    try:
        quota, period = (root / "cpu.max").read_text().split()[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError):
        pass
    try:
        quota = int((root / "cpu" / "cpu.cfs_quota_us").read_text())
        period = int((root / "cpu" / "cpu.cfs_period_us").read_text())
        return None if quota <= 0 else quota / period
    except (OSError, ValueError):
        return None


def default_workers() -> int:
    """One worker per core this process may use: its CPU affinity, capped by its cgroup's CPU quota."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    quota = cgroup_cpus()
    if quota is not None:
        cores = min(cores, math.ceil(quota))
    return max(1, cores)


def _engines(env: str) -> tuple[str | None, ...]:
    """The engine names an env's `engine` option takes (its module is imported only when it is served)."""
    if env == "phyre":
        from sim.phyre.rollout import ENGINES

        return (None, *ENGINES)
    from sim.vtools.rollout import ENGINES as VTOOLS_ENGINES

    return VTOOLS_ENGINES


class Settings(BaseSettings):
    """Everything `vaora serve` can be told. Each field is also `VAORA_<FIELD>` in the environment, and a
    `vaora serve --<field>` flag; the text under each field is its help (`--help`, docs/api.md).
    """

    model_config = SettingsConfigDict(env_prefix="VAORA_", extra="ignore", use_attribute_docstrings=True)

    host: str = "127.0.0.1"
    """Interface to bind."""
    port: int = Field(8000, ge=0, le=65535)
    """TCP port."""
    workers: int = Field(default_factory=default_workers, ge=1, le=256)
    """Worker processes of the pool (default: one per core)."""
    envs: str = "phyre,vtools"
    """Environments preloaded in every worker (comma-separated names, `sim.registry.ENVIRONMENTS`)."""
    phyre_engine: str = ""
    """The PHYRE physics: "native" (PHYRE's own Box2D in C++) or "pybox2d" (the fallback); empty: native
    when installed."""
    vtools_engine: str = "chipmunk-js"
    """The Virtual Tools physics: "chipmunk-js" (the original game's engine, under node) or "pymunk"
    (~4x faster, 95.9% agreement)."""
    vtools_levels: Path = DEFAULT_LEVELS
    """The folder of the Virtual Tools level files (Original/, Validation/); only Virtual Tools reads it
    (default: shared/reference/vtools/levels beside the checkout)."""
    expert: ExpertName = "dqn"
    """The expert `/reward` uses when an item names none."""
    expert_split: ExpertSplitName = "full"
    """The training split of the shipped expert to load (the default of `expert_split`)."""
    reward: RewardName = DEFAULT_PRESET
    """The reward preset of items that name none (`service.vaora.REWARD_PRESETS`)."""
    mc_k: int = Field(16, ge=1, le=256)
    """Rollouts per action of the Monte-Carlo expert."""
    mc_sigma: float = Field(0.02, gt=0, le=0.5)
    """Jitter std of the Monte-Carlo expert, in normalised action units (also the hybrid's)."""
    hybrid_k: int = Field(4, ge=1, le=256)
    """Rollouts per action of the hybrid expert (the learned p refined by jittered rollouts)."""
    hybrid_prior: float = Field(2.0, ge=0, le=256, allow_inf_nan=False)
    """Weight of the learned p in the hybrid expert, in rollouts (0: the MC expert)."""
    api_key: str = Field("", repr=False)
    """Bearer token(s) required on every route but health (comma-separated; empty: no auth)."""
    allowed_hosts: str = "auto"
    """Host headers served (comma-separated; `*`: any; `auto`: loopback names when bound to loopback,
    else any)."""
    header_timeout_s: float = Field(10.0, gt=0)
    """A request's headers must arrive within this (slow clients are dropped)."""
    max_header_bytes: int = Field(64 * 1024, ge=1024)
    """A request line and headers past this many bytes get 431 (the connection closes)."""
    max_rollouts_per_request: int = Field(8192, ge=1)
    """Rollouts one request may cost (1 per simulated item or PNG, 169 per GIF, 1 + K per Monte-Carlo or
    hybrid item); past it 413 before anything is queued."""
    readyz_detail: bool = False
    """With no API key set, `/readyz` shows worker PIDs and error text (debugging); with a key set they
    are shown to a caller with a valid key only."""
    body_timeout_s: float = Field(60.0, gt=0)
    """A request's body must arrive within this (408 past it)."""
    decoder_processes: int = Field(1, ge=0, le=16)
    """Helper processes that decode large bodies off the event loop."""
    queue_limit: int = Field(DEFAULT_QUEUE_LIMIT, ge=1)
    """Items accepted but not yet answered; past it a request gets 429."""
    item_timeout_s: float = Field(30.0, gt=0)
    """Per-item deadline in a worker; a worker past it is replaced."""
    worker_start_timeout_s: float = Field(120.0, gt=0)
    """How long a starting worker may take to preload before it is replaced."""
    max_body_bytes: int = Field(DEFAULT_MAX_BODY_BYTES, ge=1024)
    """Largest request body (413 past it)."""
    max_batch_items: int = Field(DEFAULT_MAX_BATCH_ITEMS, ge=1)
    """Most items in one request (413 past it)."""
    max_completion_chars: int = Field(DEFAULT_MAX_COMPLETION_CHARS, ge=1)
    """Longest completion (422 for that item past it)."""
    max_dqn_actions: int = Field(100_000, ge=1)
    """Most actions in one `/dqn` call (413 past it)."""
    outcome_cache_size: int = Field(16_384, ge=0)
    """Outcomes each worker keeps, keyed by (env, task, action, space, tool)."""
    cache_mb: float = Field(64.0, ge=0, allow_inf_nan=False)
    """Megabytes those outcomes may take in each worker (least recently used go first; 0: no cache)."""
    worker_max_rss_mb: float = Field(0.0, ge=0, allow_inf_nan=False)
    """A worker whose resident memory passes this many megabytes is replaced between chunks (nothing is
    lost; 0: never; the process backend only)."""
    chunk_items: int = Field(16, ge=1)
    """Most items sent to a worker at once."""
    graceful_timeout_s: float = Field(30.0, ge=0)
    """How long shutdown waits for accepted work."""
    log_level: str = "INFO"
    """Logging level."""
    log_json: bool = True
    """One JSON object per log line (else plain text)."""
    backend: Literal["process", "ray"] = "process"
    """Where the workers run: "process" (local processes) or "ray" (actors on a Ray cluster, one per CPU
    of the cluster unless `workers` is set; needs vaora-service[ray])."""
    ray_address: str = ""
    """The cluster of the "ray" backend: "local", "auto", "host:port", or "" for Ray's default (see
    docs/scale.md)."""
    # An episode is its attempts' text and its last answer's small PNGs (~10 KB): 1,024 of them are ~10 MB
    # and cover a GRPO step of 128 prompts x 8 rollouts played at once.
    max_sessions: int = Field(1024, ge=1, le=1_000_000)
    """Episodes the stateful protocols (OpenEnv `/ws` and HTTP, MCP `attempt`) keep open."""
    session_idle_s: float = Field(600.0, gt=0, le=86_400)
    """An episode with no call for this long is dropped (docs/openenv.md)."""

    @model_validator(mode="after")
    def _consistent(self) -> Settings:
        if self.max_batch_items > self.queue_limit:
            raise ValueError(
                f"max_batch_items ({self.max_batch_items}) must not exceed queue_limit ({self.queue_limit})"
            )
        unknown = [name for name in self.env_names() if name not in sim.names()]
        if unknown:
            raise ValueError(f"envs: unknown {', '.join(map(repr, unknown))}; known: {', '.join(sim.names())}")
        for name, value in self.env_options():
            engine = dict(value).get("engine")
            known = _engines(name)
            if engine not in known:
                raise ValueError(f"{name}_engine: {engine!r} is not one of {', '.join(map(repr, known))}")
        return self

    def api_keys(self) -> tuple[str, ...]:
        """The accepted bearer tokens (none: no auth)."""
        return tuple(key.strip() for key in self.api_key.split(",") if key.strip())

    def host_allow_list(self) -> tuple[str, ...] | None:
        """Host names served (port stripped), or None for any."""
        names = tuple(h.strip().lower() for h in self.allowed_hosts.split(",") if h.strip())
        if names == ("auto",):
            return LOOPBACK_HOSTS if self.is_loopback() else None
        return None if "*" in names or not names else names

    def is_loopback(self) -> bool:
        """True when the server binds a loopback interface only."""
        return self.host in LOOPBACK_HOSTS or self.host.startswith("127.")

    def env_names(self) -> tuple[str, ...]:
        """The preloaded environment names, in order, without blanks."""
        return tuple(name.strip() for name in self.envs.split(",") if name.strip())

    def env_options(self) -> tuple[tuple[str, tuple[tuple[str, str | None], ...]], ...]:
        """What each preloaded environment is built with (`sim.configure`), as picklable pairs."""
        engines = {"phyre": self.phyre_engine or None, "vtools": self.vtools_engine}
        return tuple((name, (("engine", engines[name]),)) for name in self.env_names() if name in engines)

    def describe(self) -> str:
        """One line per setting, for the start-up banner."""
        shown = {**self.model_dump(), "api_key": f"<{len(self.api_keys())} keys>"}
        return "\n".join(f"  {name} = {value!r}" for name, value in shown.items())


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The settings from the environment, built once per process."""
    return Settings()
