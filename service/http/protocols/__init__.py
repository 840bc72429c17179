"""The environment protocols on the same app: OpenEnv at the root (`/ws`, `/reset`, `/step`, ...) and MCP
at `/mcp`, over one session store of episodes (`service.sessions`)."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from typing import Any

from service.settings import Settings

REAP_EVERY_MIN_S = 1.0  # the idle reaper wakes at a quarter of the idle timeout, at least this far apart


def mount(app: Any, settings: Settings) -> Callable[[], AbstractAsyncContextManager[None]]:
    """Add the OpenEnv and MCP routes to `app`; the returned context (entered in the app's lifespan)
    opens the session store, reaps idle episodes, and runs MCP's session manager."""
    from service.http.protocols import openenv
    from service.http.protocols.mcp import build_mcp, mcp_app

    app.include_router(openenv.router)
    app.router.routes.extend(openenv.WEBSOCKET_ROUTES)
    server = build_mcp(app)
    app.router.routes.extend(mcp_app(server).routes)

    @asynccontextmanager
    async def running() -> AsyncIterator[None]:
        from service.sessions import SessionStore

        store = SessionStore(settings.max_sessions, settings.session_idle_s)
        app.state.sessions = store
        reaper = asyncio.create_task(_reap(store, max(REAP_EVERY_MIN_S, settings.session_idle_s / 4)))
        try:
            async with server.session_manager.run():
                yield
        finally:
            reaper.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await reaper

    return running


async def _reap(store: Any, every_s: float) -> None:
    """Drop idle episodes even when no call comes (calls reap too, so this only frees memory sooner)."""
    while True:
        await asyncio.sleep(every_s)
        store.reap()


__all__ = ["mount"]
