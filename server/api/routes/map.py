"""The hospital map: the whole file, its stations, its lanes sampled for drawing."""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter

from protocol.hospital_map import LANE_SAMPLE_STEP_M, HospitalMap, Lane
from server.api.deps import DispatcherDep, ViewerDep
from server.api.errors import AUTH, responses
from server.schemas import LanePublic, PosePublic, StationPublic

router = APIRouter(prefix="/map", tags=["map"])
_ERRORS = responses(*AUTH)
DRAW_STEP_M = 0.1  # [m] spacing of the lane points served to dashboards


@router.get("", responses=_ERRORS)
async def read_map(_principal: ViewerDep, dispatcher: DispatcherDep) -> dict[str, Any]:
    """The map as loaded (docs/map-format.md), validated."""
    return dispatcher.floor.hospital.model_dump(mode="json")


@router.get("/stations", response_model=list[StationPublic], responses=_ERRORS)
async def list_stations(_principal: ViewerDep, dispatcher: DispatcherDep) -> list[StationPublic]:
    return stations_of(dispatcher.floor.hospital)


@router.get("/lanes", response_model=list[LanePublic], responses=_ERRORS)
async def list_lanes(_principal: ViewerDep, dispatcher: DispatcherDep) -> list[LanePublic]:
    return [lane_public(lane) for lane in dispatcher.floor.hospital.lanes]


def stations_of(hospital: HospitalMap) -> list[StationPublic]:
    return [
        StationPublic(
            name=st.name,
            kind=st.kind,
            lane=st.lane,
            pose=PosePublic(x=st.pose.x, y=st.pose.y, yaw_rad=st.pose.yaw_rad),
            area=st.area,
        )
        for st in hospital.stations
    ]


def lane_public(lane: Lane) -> LanePublic:
    """The centreline thinned from its 1 cm sampling to about every ``DRAW_STEP_M``."""
    points = lane.centreline
    stride = max(1, round(DRAW_STEP_M / LANE_SAMPLE_STEP_M))
    keep = np.unique(np.r_[np.arange(0, len(points), stride), len(points) - 1])
    return LanePublic(
        id=lane.id,
        color=lane.color,
        rgb=lane.rgb,
        width_m=lane.width_m,
        points=[(round(float(x), 3), round(float(y), 3)) for x, y in points[keep]],
    )
