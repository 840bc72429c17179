"""`vaora serve`: start the HTTP reward server on its embedded defaults (flags override VAORA_ env vars)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from service.settings import Settings

# Flags -> Settings fields; every field is also VAORA_<FIELD> in the environment.
FLAGS: tuple[tuple[str, type, str], ...] = (
    ("host", str, "interface to bind"),
    ("port", int, "TCP port"),
    ("workers", int, "worker processes (default: one per core)"),
    ("envs", str, "environments preloaded in each worker, comma-separated"),
    ("expert", str, "default expert of /reward: dqn, mc, hybrid, sim or none"),
    ("expert_split", str, "split of the shipped expert to load: full, cross1, cross2 or cross3"),
    ("reward", str, "default reward preset: vaora, vaora-rg-rp, vaora-rg-rc, vaora-rg, eg or binary"),
    ("mc_k", int, "rollouts per action of the Monte-Carlo expert"),
    ("mc_sigma", float, "jitter std of the Monte-Carlo expert (normalised units)"),
    ("hybrid_k", int, "rollouts per action of the hybrid expert"),
    ("hybrid_prior", float, "weight of the learned p in the hybrid expert, in rollouts"),
    ("allowed_hosts", str, "Host headers served, comma-separated ('*': any; 'auto': loopback names on loopback)"),
    ("header_timeout_s", float, "seconds a request's headers may take"),
    ("max_header_bytes", int, "largest request line and headers in bytes (431 past it)"),
    ("body_timeout_s", float, "seconds a request's body may take"),
    ("queue_limit", int, "items accepted and not yet answered before 429"),
    ("item_timeout_s", float, "per-item deadline in seconds"),
    ("max_body_bytes", int, "largest request body"),
    ("max_batch_items", int, "most items per request"),
    ("max_rollouts_per_request", int, "most rollouts one request may cost (413 past it)"),
    ("max_completion_chars", int, "longest completion"),
    ("max_dqn_actions", int, "most actions per /dqn call"),
    ("outcome_cache_size", int, "outcomes cached per worker"),
    ("log_level", str, "logging level"),
    ("backend", str, "where workers run: process, or ray (actors on a Ray cluster)"),
    ("ray_address", str, "Ray cluster of --backend ray: local, auto or HOST:PORT"),
)


def settings_from(args: argparse.Namespace) -> Settings:
    """Settings from the environment, overridden by the flags given."""
    overrides: dict[str, Any] = {
        name: getattr(args, name) for name, _, _ in FLAGS if getattr(args, name) is not None
    }
    if args.plain_logs:
        overrides["log_json"] = False
    return Settings(**overrides)


def run(args: argparse.Namespace) -> int:
    """Print the settings, then serve until SIGINT/SIGTERM (finishing accepted work)."""
    import uvicorn
    from pydantic import ValidationError

    from service import logging as service_logging
    from service.http.app import create_app
    from service.http.protocol import protocol_with_deadline

    try:
        settings = settings_from(args)
    except ValidationError as exc:
        print(f"vaora serve: bad setting: {exc}", file=sys.stderr)
        return 2
    if settings.backend == "ray":
        from service.pool.ray_cluster import RayUnavailableError, ray_module

        try:
            ray_module()
        except RayUnavailableError as exc:
            print(f"vaora serve: {exc}", file=sys.stderr)
            return 2
    service_logging.configure(settings.log_level, settings.log_json)
    if not settings.is_loopback() and not settings.api_keys():
        print(
            f"vaora serve: WARNING: serving on {settings.host} (beyond loopback) with no VAORA_API_KEY: "
            f"anyone who can reach this port can use it",
            file=sys.stderr,
            flush=True,
        )
    print(
        f"vaora serve on http://{settings.host}:{settings.port} (docs at /docs) with:\n{settings.describe()}",
        file=sys.stderr,
        flush=True,
    )
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_config=None,
        access_log=False,
        timeout_graceful_shutdown=int(settings.graceful_timeout_s) or None,
        log_level=settings.log_level.lower(),
        http=protocol_with_deadline(settings.header_timeout_s, settings.max_header_bytes),
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `vaora serve`."""
    parser = subparsers.add_parser(
        "serve",
        help="start the HTTP reward server",
        description="Every flag is also an environment variable VAORA_<NAME>.",
    )
    for name, kind, text in FLAGS:
        parser.add_argument(
            "--" + name.replace("_", "-"),
            dest=name,
            type=kind,
            default=None,
            help=f"{text} (VAORA_{name.upper()})",
        )
    parser.add_argument("--plain-logs", action="store_true", help="plain-text logs instead of JSON lines")
    parser.set_defaults(func=run)
