"""`vaora serve`: start the HTTP reward server on its embedded defaults (flags override VAORA_ env vars)."""

from __future__ import annotations

import argparse
import errno
import sys
import typing
from typing import Any

from service.settings import Settings

# Secrets are read from the environment only: a flag would show them in `ps`.
ENV_ONLY = ("api_key",)


def flags() -> dict[str, Any]:
    """The `Settings` fields that are flags, by field name (every field but `ENV_ONLY`)."""
    return {name: field for name, field in Settings.model_fields.items() if name not in ENV_ONLY}


def settings_from(args: argparse.Namespace) -> Settings:
    """Settings from the environment, overridden by the flags given."""
    overrides: dict[str, Any] = {
        name: getattr(args, name) for name in flags() if getattr(args, name) is not None
    }
    if args.plain_logs:
        overrides["log_json"] = False
    return Settings(**overrides)


def port_in_use(host: str, port: int) -> str | None:
    """Why `host:port` cannot be bound (checked before any worker starts), or None when it can.

    The socket options are uvicorn's (SO_REUSEADDR), so a port in TIME_WAIT is free here as there.
    """
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except OSError as exc:
        return f"cannot resolve the host ({exc.strerror or exc})"
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            return "the address is already in use" if exc.errno == errno.EADDRINUSE else (exc.strerror or str(exc))
    return None


def silent_fallback(settings: Settings) -> str | None:
    """Why serving would run PHYRE on the pybox2d fallback without being told to, or None.

    The fallback is 99.7% faithful: serving it because the native core was not built would change every
    reward with no sign of it, so it is served only when `VAORA_PHYRE_ENGINE=pybox2d` asks for it.
    """
    if "phyre" not in settings.env_names() or settings.phyre_engine:
        return None
    from sim.phyre.rollout import default_engine_name

    if default_engine_name() == "native":
        return None
    return ("the native PHYRE core (phyre_native) is not installed, so PHYRE would run on the pybox2d "
            "fallback; build it (`make install`, or `pip install ./native`) or set "
            "VAORA_PHYRE_ENGINE=pybox2d to serve the fallback on purpose")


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
    fallback = silent_fallback(settings)
    if fallback:
        print(f"vaora serve: refusing to start: {fallback}", file=sys.stderr)
        return 2
    busy = port_in_use(settings.host, settings.port)
    if busy:
        print(f"vaora serve: cannot listen on http://{settings.host}:{settings.port}: {busy} (another "
              "vaora serve? pick another --port / VAORA_PORT)", file=sys.stderr)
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
    """Add `vaora serve`: one flag per setting (`Settings.model_fields`), with its help and default."""
    parser = subparsers.add_parser(
        "serve",
        help="start the HTTP reward server",
        description="Every flag is also an environment variable VAORA_<NAME>; a flag wins over the variable.",
        epilog="Environment only: " + "; ".join(
            f"VAORA_{name.upper()}: {_help(Settings.model_fields[name])}" for name in ENV_ONLY),
    )
    for name, field in flags().items():
        parser.add_argument("--" + name.replace("_", "-"), dest=name, default=None, help=(
            f"{_help(field)} (default {_default(field)}; VAORA_{name.upper()})"), **_kind(field))
    parser.add_argument("--plain-logs", action="store_true", help="plain-text logs instead of JSON lines")
    parser.set_defaults(func=run)


def _help(field: Any) -> str:
    return " ".join((field.description or "").split()).rstrip(".").replace("%", "%%")


def _default(field: Any) -> str:
    if field.default_factory is not None:
        return f"{field.default_factory()} here"
    return repr(field.default).replace("%", "%%")


def _kind(field: Any) -> dict[str, Any]:
    """argparse's `type`/`choices`/`action` for a field's annotation."""
    annotation = field.annotation
    if typing.get_origin(annotation) is typing.Literal:
        return {"choices": typing.get_args(annotation)}
    if annotation is bool:
        return {"action": argparse.BooleanOptionalAction}
    return {"type": annotation}
