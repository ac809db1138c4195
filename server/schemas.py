"""Public JSON shapes of the REST API and the event stream, kept apart from the tables.

Services build these for event payloads and routes return them, so a ride looks
the same in ``GET /api/v1/rides/{id}`` and in a ``ride.updated`` event.
"""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from protocol.states import RidePriority, RideStatus, RobotStatus

STATION_NAME = r"^[A-Za-z0-9][A-Za-z0-9 _.-]*$"
ROBOT_ID = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
# Opaque references only (an encounter number, a barcode): no spaces, so no names.
PATIENT_REF = r"^[A-Za-z0-9][A-Za-z0-9_.:-]*$"


class _Strict(BaseModel):
    # Unknown fields are refused: a client sending ``patient_name`` gets a 422, not storage.
    model_config = ConfigDict(extra="forbid")


class RideCreate(_Strict):
    """A ride request from hospital staff."""

    model_config = ConfigDict(
        extra="forbid",
        # Stations of maps/demo_hospital.yaml, the default map: /docs' "Try it out" works
        # on a fresh `towfleet serve` (tests/server/api/test_openapi_schema.py).
        json_schema_extra={
            "examples": [
                {"pickup": "lobby-1", "destination": "radiology-1", "priority": "normal"},
                {
                    "pickup": "ward-a-1",
                    "destination": "radiology-1",
                    "priority": "urgent",
                    "wheelchair_model": "bariatric-22",
                    "patient_ref": "ENC-2024-00017",
                },
            ]
        },
    )

    pickup: str = Field(
        min_length=1, max_length=64, pattern=STATION_NAME, description="station name"
    )
    destination: str = Field(
        min_length=1, max_length=64, pattern=STATION_NAME, description="station name"
    )
    priority: RidePriority = "normal"
    wheelchair_model: str | None = Field(
        default=None, min_length=1, max_length=64, description="a model of the wheelchair catalog"
    )
    patient_ref: str | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        pattern=PATIENT_REF,
        description="opaque reference for the hospital's own systems; never a name or health data",
    )


class RidePublic(BaseModel):
    id: str = Field(description="opaque ride id")
    status: RideStatus
    pickup: str
    destination: str
    priority: RidePriority
    wheelchair_model: str | None
    patient_ref: str | None
    robot_id: str | None
    failure_reason: str | None
    docking_blocked: str | None = Field(
        default=None,
        description="while the docking waits for staff: the robot's report of the chair it "
        "measured out of reach (its offset from the floor marks); move the chair onto the "
        "marks, then POST .../retry-docking",
    )
    created_at: datetime
    updated_at: datetime


class RideEventPublic(BaseModel):
    """One transition of a ride, from the audit log."""

    at: datetime
    from_status: RideStatus | None
    to_status: RideStatus
    actor: str
    reason: str | None


class RideDetail(RidePublic):
    events: list[RideEventPublic]


class RidePage(BaseModel):
    items: list[RidePublic]
    next_cursor: str | None = Field(
        description="pass as ?cursor= for the next page; null at the end"
    )


class PosePublic(BaseModel):
    x: float = Field(description="[m] in the map frame")
    y: float = Field(description="[m] in the map frame")
    yaw_rad: float


class RobotCreate(_Strict):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"id": "tow-01", "name": "Tow 1"}]}
    )

    id: str = Field(pattern=ROBOT_ID, min_length=1, max_length=64)
    name: str = Field(min_length=1, max_length=128)


class PointPublic(BaseModel):
    x: float = Field(description="[m] in the map frame")
    y: float = Field(description="[m] in the map frame")


class BlockedPublic(BaseModel):
    """A robot held by something in its way longer than its limit (its protective field)."""

    obstacle: Literal["person", "object", "robot", "obstacle"] = Field(
        description="what the robot's depth camera takes it for ('obstacle': cannot tell)"
    )
    since: datetime = Field(description="when the robot stopped for it")
    reason: str | None = Field(default=None, description="the robot's own words")
    at: PointPublic | None = Field(
        default=None, description="where its depth camera saw it (the robot's estimate)"
    )


class RobotPublic(BaseModel):
    id: str
    name: str
    status: RobotStatus
    status_reason: str | None = Field(description="why the robot is paused, in fault, ...")
    connected: bool
    battery_soc: float | None = Field(description="state of charge, 0..1")
    pose: PosePublic | None
    mode: str | None
    speed_mps: float | None
    cross_track_m: float | None
    ride_id: str | None
    last_seen_at: datetime | None
    blocked: BlockedPublic | None = Field(
        default=None, description="held by an obstacle (cleared when it drives on)"
    )


class StationPublic(BaseModel):
    name: str
    kind: Literal["pickup", "destination", "depot", "charger"]
    lane: str
    pose: PosePublic
    area: str | None


class LanePublic(BaseModel):
    id: str
    color: str
    rgb: tuple[int, int, int]
    width_m: float
    points: list[tuple[float, float]] = Field(description="centreline [m], about every 0.1 m")


class TurnPublic(BaseModel):
    s_m: float = Field(description="arc length on the leg's lane where the turn is")
    turn: Literal["left", "right", "straight"]


class LegPublic(BaseModel):
    lane_id: str
    color: str
    rgb: tuple[int, int, int]
    distance_m: float
    eta_s: float
    start_xy: tuple[float, float]
    end_xy: tuple[float, float]
    turns: list[TurnPublic]


class RoutePreview(BaseModel):
    from_station: str = Field(serialization_alias="from")
    to_station: str = Field(serialization_alias="to")
    mode: Literal["towing", "any"]
    distance_m: float
    eta_s: float
    transfers: int
    legs: list[LegPublic]


class ErrorItem(BaseModel):
    """One invalid input of a 422: where it is, what is wrong with it, and its kind."""

    loc: list[str | int] = Field(description='e.g. ["body", "pickup"] or ["query", "cursor"]')
    msg: str
    type: str = Field(description="machine-readable kind, e.g. unknown_station")


class ErrorPublic(BaseModel):
    """Every error body the API answers with, whatever its status."""

    detail: str | list[ErrorItem] = Field(
        description="the reason; for a 422, the invalid inputs one by one"
    )
    message: str = Field(description="one line a person can act on, naming what is at fault")
