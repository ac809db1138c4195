"""The dispatcher's ASGI app: ``create_app(settings)``.

Routes under ``/api/v1`` (OpenAPI at ``/docs``), the agent link at
``/api/v1/agents/{robot_id}/link``, and ``/healthz``, ``/readyz``, ``/metrics``.
The schema is migrated and the background loop started in the lifespan.

Middleware, outermost first: security headers on every answer, request metrics,
the body reader (size and time limits), CORS, and the WebSocket guard (origins and
connection caps). Rate limits are in the token dependencies (``server.api.deps``).
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from protocol.hospital_map import HospitalMap, load_map
from server.api import health
from server.api.docs import docs_router
from server.api.errors import install_error_handlers
from server.api.limits import RequestLimits
from server.api.middleware import BodyReader, RequestMetrics, SecurityHeaders
from server.api.routes import api_router, operation_id
from server.api.websocket_guard import WebSocketGuard
from server.db.session import Database
from server.link import router as link_router
from server.services.dispatcher import Dispatcher
from server.settings import Settings

DESCRIPTION = """\
Hospital staff request wheelchair rides; the dispatcher assigns a towing robot,
routes it along the coloured floor lanes and follows the ride to the end.

Authenticate with `Authorization: Bearer <token>` (`towfleet tokens create`).
Roles: **staff** (rides, reading the fleet, pause and e-stop), **admin**
(everything, plus robot commands and registration), **agent** (its robot's link).
"""


def create_app(
    settings: Settings, *, hospital: HospitalMap | None = None, run_loop: bool = True
) -> FastAPI:
    """Build the app; the map is read now so a bad map fails before serving."""
    hospital = hospital if hospital is not None else load_map(settings.map_path)
    db = Database(settings.resolved_database_url(), schema=settings.database_schema)
    dispatcher = Dispatcher(settings, hospital, db=db)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        await dispatcher.start(run_loop=run_loop)
        try:
            yield
        finally:
            await dispatcher.stop()

    app = FastAPI(
        title="TowFleet dispatcher",
        version="1.0.0",
        description=DESCRIPTION,
        lifespan=lifespan,
        generate_unique_id_function=operation_id,
        docs_url=None,  # served from local files by docs_router
        redoc_url=None,
        # FastAPI's native OpenTelemetry asks the global providers on every request
        # (about 7 % of a ride request's CPU); only when asked for.
        telemetry=None
        if settings.opentelemetry
        else {"tracing": False, "metrics": False, "logs": False},
    )
    app.state.dispatcher = dispatcher
    app.state.link_hub = dispatcher.hub
    app.state.limits = RequestLimits.from_settings(settings)
    install_error_handlers(app)
    app.include_router(api_router)
    app.include_router(link_router)
    app.include_router(health.router)
    app.include_router(docs_router(app))
    app.add_middleware(
        WebSocketGuard,
        allowed_origins=settings.cors_origins,
        max_total=settings.ws_max_connections,
        max_per_credential=settings.ws_max_per_credential,
    )
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type", "Idempotency-Key"],
        )
    app.add_middleware(
        BodyReader, max_bytes=settings.max_body_bytes, timeout_s=settings.body_timeout_s
    )
    app.add_middleware(RequestMetrics, metrics=dispatcher.metrics)
    app.add_middleware(SecurityHeaders)
    return app
