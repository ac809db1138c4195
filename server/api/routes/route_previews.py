"""Route previews: the lane colours a ride would follow, with distances and ETAs."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query

from server.api.deps import DispatcherDep, ViewerDep
from server.api.errors import AUTH, InvalidParameter, responses
from server.domain.errors import InvalidRequest
from server.schemas import LegPublic, RoutePreview, TurnPublic

router = APIRouter(prefix="/routes", tags=["routes"])


@router.get(
    "/preview",
    response_model=RoutePreview,
    responses=responses(*AUTH, 422),
)
async def preview_route(
    _principal: ViewerDep,
    dispatcher: DispatcherDep,
    from_station: Annotated[str, Query(alias="from", min_length=1, max_length=64)],
    to_station: Annotated[str, Query(alias="to", min_length=1, max_length=64)],
    mode: Literal["towing", "any"] = "towing",
) -> RoutePreview:
    """Legs from station ``from`` to station ``to``; towing prefers fewest lane changes."""
    floor = dispatcher.floor
    try:
        route = floor.route(
            from_station, to_station, mode=mode, start_field="from", goal_field="to"
        )
    except InvalidRequest as exc:
        raise InvalidParameter("query", exc) from exc
    settings = dispatcher.settings
    speed_mps = settings.towing_speed_mps if mode == "towing" else settings.standalone_speed_mps
    rgb = {lane.id: lane.rgb for lane in floor.hospital.lanes}
    legs = [
        LegPublic(
            lane_id=leg.lane_id,
            color=leg.color,
            rgb=rgb[leg.lane_id],
            distance_m=round(leg.distance_m, 3),
            eta_s=round(leg.distance_m / speed_mps, 1),
            start_xy=leg.start_xy,
            end_xy=leg.end_xy,
            turns=[TurnPublic(s_m=round(t.s_m, 3), turn=t.turn) for t in leg.turns],
        )
        for leg in route.legs
    ]
    return RoutePreview(
        from_station=from_station,
        to_station=to_station,
        mode=mode,
        distance_m=round(route.distance_m, 3),
        eta_s=round(route.eta_s(speed_mps), 1),
        transfers=route.transfers,
        legs=legs,
    )
