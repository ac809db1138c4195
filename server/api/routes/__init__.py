"""One router per resource; ``api_router`` gathers them under ``/api/v1``."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.routes import events, map, rides, robots, route_previews

api_router = APIRouter(prefix="/api/v1")
for module in (rides, robots, map, route_previews, events):
    api_router.include_router(module.router)
