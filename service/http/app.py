"""The FastAPI app: lifespan (pool, decoder, tasks), the edge middleware, error mapping, OpenAPI."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException

from service import logging as service_logging
from service.errors import ItemError, ServiceError, from_validation_errors
from service.http.decoder import Decoder
from service.http.deps import Runtime, strict_query
from service.http.limits import Limits
from service.http.metrics import Metrics
from service.http.middleware import DOCS_ASSETS, EdgeMiddleware, error_response
from service.http.openapi import HAND_READ_MODELS, component_schemas
from service.http.pools import build_pool, worker_spec  # noqa: F401  (also imported from here)
from service.http.protocols import mount as mount_protocols
from service.http.routes import ROUTERS
from service.http.routes.common import FastJSONResponse
from service.settings import Settings, get_settings

API_DESCRIPTION = (
    "VAORA rewards as a service: simulate actions, score completions, ask the expert. "
    'Item endpoints take one item or `{"items": [...]}` and answer in input order; a failed item is '
    '`{"error": {code, field, message, status}}`. See docs/api.md.'
)


def _install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ServiceError)
    async def _service(_: Request, exc: ServiceError) -> JSONResponse:
        retry = exc.retry_after if exc.retry_after is not None else (2 if exc.error.status == 503 else None)
        return error_response(exc.error, retry)

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [{k: v for k, v in e.items() if k in ("loc", "msg", "type")} for e in exc.errors()]
        loc_free = [
            {**e, "loc": tuple(p for p in e.get("loc", ()) if p not in ("query", "path"))} for e in errors
        ]
        return error_response(from_validation_errors(loc_free))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "invalid")
        headers = dict(exc.headers or {})  # a 405 carries `Allow` (RFC 9110 section 15.5.6)
        message = str(exc.detail)
        if exc.status_code == 405 and "Allow" in headers:
            message = f"method: {request.method[:16]} is not allowed here; allowed: {headers['Allow']}"
        error = ItemError(code=code, field="method" if exc.status_code == 405 else "path", message=message)
        return JSONResponse(
            {"error": {**error.to_dict(), "status": exc.status_code}}, status_code=exc.status_code,
            headers=headers,
        )



def _load_envs(settings: Settings) -> dict[str, Any]:
    import sim

    for name, options in settings.env_options():
        sim.configure(name, **dict(options))
    envs = {}
    for name in settings.env_names():
        env = sim.get(name)
        env.task_ids()
        envs[name] = env
    return envs


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app; the pool and the tasks start in its lifespan, never at import."""
    settings = settings or get_settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        log = service_logging.get_logger()
        log.info("starting", extra={"fields": {"settings": settings.model_dump(exclude={"api_key"})}})
        pool = build_pool(settings)
        limits = Limits.of(settings)
        decoder = Decoder(limits, settings.decoder_processes)
        runtime = Runtime(settings=settings, limits=limits, pool=pool, decoder=decoder, metrics=metrics, envs={})
        metrics.watch_pool(pool.stats)
        app.state.runtime = runtime
        pool.start()
        decoder.start()
        try:
            runtime.envs = await asyncio.to_thread(_load_envs, settings)
            metrics.engines({name: env.engine_name for name, env in runtime.envs.items()})
        except Exception as exc:  # /readyz reports it; the server still answers
            runtime.load_error = f"loading envs failed: {type(exc).__name__}: {exc}"
            log.error(runtime.load_error)
        lag = asyncio.ensure_future(metrics.watch_loop())
        try:
            async with protocols():
                yield
        finally:
            lag.cancel()
        log.info("shutting down: finishing accepted work")
        await asyncio.to_thread(pool.close, settings.graceful_timeout_s)
        decoder.close()
        log.info("stopped")

    # Swagger UI and ReDoc from the fastapi-offline package's files: /docs works with no internet.
    app = FastAPIOffline(
        title="vaora-service", version="0.1.0", description=API_DESCRIPTION, lifespan=lifespan,
        static_url=DOCS_ASSETS, dependencies=[Depends(strict_query)], default_response_class=FastJSONResponse,
    )
    for router in ROUTERS:
        app.include_router(router)
    protocols = mount_protocols(app, settings)  # OpenEnv at the root, MCP at /mcp
    _install_error_handlers(app)
    app.add_middleware(EdgeMiddleware, settings=settings, metrics=metrics)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title, version=app.version, description=app.description, routes=app.routes
            )
            components = schema.setdefault("components", {})
            components.setdefault("schemas", {}).update(component_schemas(HAND_READ_MODELS))
            if settings.api_keys():  # Swagger UI's "Authorize" then sends the key
                components["securitySchemes"] = {"bearer": {"type": "http", "scheme": "bearer"}}
                schema["security"] = [{"bearer": []}]
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
