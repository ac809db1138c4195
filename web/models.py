"""What the dashboard reads from the dispatcher's public API, parsed leniently.

The dashboard is a client like any other: it only knows the documented JSON of
``GET /api/v1/robots``, ``GET /api/v1/rides`` and the ``/api/v1/events`` stream.
Every model ignores unknown fields, so a newer dispatcher that adds fields does not
break an older dashboard, and every telemetry field is optional: an agent that does
not send camera thumbnails simply shows none.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any, Literal, TypeVar

from pydantic import AliasChoices, BaseModel, ConfigDict, Field, ValidationError

from protocol.geometry import Pose2D

Priority = Literal["normal", "urgent"]
RobotAction = Literal["pause", "resume", "estop", "release"]
EventType = Literal["ride.updated", "robot.updated", "robot.telemetry"]
XY = tuple[float, float]


class _Wire(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True, populate_by_name=True)


class PoseWire(_Wire):
    """A planar pose in the global frame G as the API writes it."""

    x: float = Field(description="[m]")
    y: float = Field(description="[m]")
    yaw_rad: float = 0.0

    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw_rad)


class PointWire(_Wire):
    """A point in G as the API writes it."""

    x: float = Field(description="[m]")
    y: float = Field(description="[m]")


class BlockedInfo(_Wire):
    """A robot its protective field has held before something in its way longer than
    its limit (``blocked`` of a robot row), until it drives on."""

    obstacle: str = "obstacle"  # person, object, robot, or obstacle (cannot tell)
    since: datetime
    reason: str | None = None
    at: PointWire | None = None  # where its depth camera saw it, if it said

    def since_time(self) -> datetime:
        return _aware(self.since)


class RobotInfo(_Wire):
    """One row of ``GET /api/v1/robots`` (and the data of a ``robot.updated`` event)."""

    id: str
    name: str = ""
    status: str = "offline"
    status_reason: str | None = None
    connected: bool = False
    battery_soc: float | None = Field(None, description="state of charge, 0..1")
    pose: PoseWire | None = None
    mode: str | None = None
    speed_mps: float | None = None
    cross_track_m: float | None = None
    ride_id: str | None = None
    last_seen_at: datetime | None = None
    blocked: BlockedInfo | None = None

    @property
    def label(self) -> str:
        return self.name or self.id


class RideInfo(_Wire):
    """One ride of ``GET /api/v1/rides`` (and the data of a ``ride.updated`` event)."""

    id: str
    status: str
    pickup: str
    destination: str
    priority: str = "normal"
    wheelchair_model: str | None = None
    robot_id: str | None = None
    failure_reason: str | None = None
    docking_blocked: str | None = None  # the robot's report while its docking waits for staff
    created_at: datetime
    updated_at: datetime | None = None

    def created_time(self) -> datetime:
        return _aware(self.created_at)

    def version_time(self) -> datetime:
        """When this state of the ride was written; orders two copies of one ride."""
        return _aware(self.updated_at or self.created_at)


class RideRequest(_Wire):
    """The body of ``POST /api/v1/rides``."""

    pickup: str = Field(min_length=1)
    destination: str = Field(min_length=1)
    priority: Priority = "normal"
    wheelchair_model: str | None = None


class RouteLeg(_Wire):
    """One leg of a planned route: follow the lane of ``color`` from ``start`` to ``end``.

    A leg carries either the polyline itself (``points``, metres in G) or its ends,
    each a station name or an ``[x, y]`` point, to be cut out of the map's lane.
    """

    color: str | None = None
    rgb: tuple[int, int, int] | None = None
    lane: str | None = Field(None, validation_alias=AliasChoices("lane", "lane_id"))
    points: list[XY] | None = None
    start: str | XY | None = Field(None, validation_alias=AliasChoices("start", "start_xy"))
    end: str | XY | None = Field(None, validation_alias=AliasChoices("end", "end_xy"))


class RoutePreview(_Wire):
    """``GET /api/v1/routes/preview``: the lanes a ride would follow, with its ETA."""

    distance_m: float
    eta_s: float
    transfers: int = 0
    legs: list[RouteLeg] = []

    def summary(self) -> str:
        """'38 m, about 1 min 16 s, 1 lane change: red → blue'."""
        minutes, seconds = divmod(round(self.eta_s), 60)
        eta = f"{minutes} min {seconds:02d} s" if minutes else f"{seconds} s"
        changes = f"{self.transfers} lane change" + ("" if self.transfers == 1 else "s")
        colours = " → ".join(leg.color or leg.lane or "?" for leg in self.legs)
        return f"{self.distance_m:.0f} m, about {eta}, {changes}: {colours}"


class SignedIn(_Wire):
    """``POST /api/v1/auth/login``'s answer: a person's own short-lived bearer."""

    access_token: str = Field(repr=False)  # never in a log line or a repr
    username: str
    role: str
    expires_at: datetime | None = None

    @property
    def is_admin(self) -> bool:
        return self.role == "admin"


class Handoff(_Wire):
    """``POST /api/v1/auth/oidc/handoffs``: a tab's OpenID Connect sign-in link."""

    nonce: str = Field(repr=False)
    login_url: str = Field(repr=False)
    provider_name: str
    expires_in_s: float


class WheelchairTelemetry(_Wire):
    docked: bool = False
    model: str | None = None
    pose: PoseWire | None = Field(None, description="the chair frame W in G")


class Telemetry(_Wire):
    """The data of one ``robot.telemetry`` event, relayed by the dispatcher from the agent."""

    robot_id: str
    pose: PoseWire | None = None
    mode: str | None = None
    speed_mps: float | None = None
    waypoints: list[XY] = []
    arc: list[XY] | None = Field(None, validation_alias=AliasChoices("arc", "virtual_arc"))
    route: list[RouteLeg] = Field([], validation_alias=AliasChoices("route", "route_legs", "legs"))
    thumbnail_jpeg_b64: str | None = Field(
        None, validation_alias=AliasChoices("thumbnail_jpeg_b64", "camera_jpeg_b64")
    )
    mask_b64: str | None = Field(
        None,
        validation_alias=AliasChoices("mask_png_b64", "mask_jpeg_b64", "lane_mask_png_b64"),
        description="the binary lane mask, PNG or JPEG",
    )
    battery_soc: float | None = None
    cross_track_m: float | None = None
    wheelchair: WheelchairTelemetry | None = None


class EventEnvelope(_Wire):
    """One message of ``/api/v1/events``."""

    type: str
    seq: int | None = None
    at: datetime | None = None
    data: dict[str, Any] = {}


M = TypeVar("M", bound=BaseModel)


def parse_lenient(model: type[M], data: Mapping[str, Any]) -> M:
    """Validate ``data``, dropping optional fields that fail rather than the whole record.

    A telemetry message with one malformed field (say a NaN-laden arc) still moves
    the robot; a record whose required fields are bad raises ``ValidationError``.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        bad = {str(err["loc"][0]) for err in exc.errors() if err["loc"]}
        required = {name for name, f in model.model_fields.items() if f.is_required()}
        if not bad or bad & required:
            raise
        aliases = _aliases_of(model, bad)
        kept = {k: v for k, v in data.items() if k not in aliases}
        return model.model_validate(kept)


def _aliases_of(model: type[BaseModel], fields: set[str]) -> set[str]:
    names = set(fields)
    for name, info in model.model_fields.items():
        alias = info.validation_alias
        if isinstance(alias, AliasChoices) and (
            name in fields or any(str(c) in fields for c in alias.choices)
        ):
            names |= {name, *(str(c) for c in alias.choices)}
    return names


def finite_points(points: list[XY] | None) -> list[XY]:
    """The points with both coordinates finite (agents may send NaN for "unknown")."""
    return [p for p in points or [] if math.isfinite(p[0]) and math.isfinite(p[1])]


def _aware(moment: datetime) -> datetime:
    """Naive timestamps from the API are UTC."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=UTC)
