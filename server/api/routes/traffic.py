"""Traffic: the reservations robots hold, who waits for what, and what is blocked."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from server.api.deps import DispatcherDep, ViewerDep
from server.api.errors import AUTH, responses

router = APIRouter(prefix="/traffic", tags=["traffic"])
_ERRORS = responses(*AUTH)


@router.get("", responses=_ERRORS)
async def read_traffic(_principal: ViewerDep, dispatcher: DispatcherDep) -> dict[str, Any]:
    """Reservations (robot, resource, direction, outline to draw), waits (who waits for
    which resource, held by whom, for how long), blocked resources and deadlock counts.
    ``enabled`` is false when the dispatcher runs with traffic management off."""
    traffic = dispatcher.traffic
    if traffic is None:
        return {"enabled": False, "reservations": [], "waits": [], "blocked": []}
    return {"enabled": True, **traffic.snapshot()}
