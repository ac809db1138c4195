"""One router per resource; ``api_router`` gathers them under ``/api/v1``."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.routes import events, map, rides, robots, routes

api_router = APIRouter(prefix="/api/v1")
for module in (rides, robots, map, routes, events):
    api_router.include_router(module.router)
