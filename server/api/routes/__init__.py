"""One router per resource; ``api_router`` gathers them under ``/api/v1``.

``operation_id`` names each operation for generated clients, as the FastAPI
full-stack template does with the route's tag and name, here without the
resource's own noun: ``create_ride`` under ``rides`` is ``rides-create``, a
client's ``rides_create``. The ids are part of the API: renaming a handler
renames a generated client's function.
"""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.routing import APIRoute

from server.api.routes import (
    auth,
    events,
    map,
    oidc,
    rides,
    robots,
    route_previews,
    traffic,
    users,
)

api_router = APIRouter(prefix="/api/v1")
for module in (rides, robots, map, route_previews, traffic, events, auth, oidc, users):
    api_router.include_router(module.router)


def operation_id(route: APIRoute) -> str:
    """``rides-create`` for ``create_ride`` tagged ``rides``; ``map-list-stations`` ..."""
    tag = str(route.tags[0]) if route.tags else "api"
    nouns = {tag, tag.removesuffix("s")}
    words = [w for w in route.name.split("_") if w not in nouns]
    return "-".join([tag, *words])
