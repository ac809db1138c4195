"""The parts of agent-link messages (``protocol.agent_link``): limits, names, poses,
order nodes and edges, errors; shared by the messages and re-exported with them.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

PROTOCOL_VERSION: Literal["1.0"] = "1.0"
MAX_MESSAGE_BYTES = 512 * 1024  # [bytes] largest frame either side accepts
MAX_THUMBNAIL_BYTES = 64 * 1024  # [bytes] decoded camera / lane-mask thumbnail
MAX_NODES = 256  # per order
MAX_ACTIONS_PER_NODE = 8
MAX_TURNS_PER_EDGE = 64
MAX_TRAJECTORY_POINTS = 2000  # per edge (a point every ~0.25 m: 500 m of lane)
MAX_WAYPOINTS = 64  # per telemetry polyline
MAX_ERRORS = 16  # per state
# Bounds on every number, so that one robot's absurd report (a finite 1e308) cannot
# overflow the dispatcher's arithmetic; the dispatcher also checks poses against its map.
MAX_COORD_M = 10_000.0  # [m] |x|, |y| of any position in G: no hospital floor is 10 km across
MAX_DISTANCE_M = 10_000.0  # [m] an arc length or a distance along lanes
MAX_YAW_RAD = 2 * math.pi  # [rad] |yaw|: one turn either way
MAX_SPEED_MPS = 3.0  # [m/s] a robot indoors, alone or towing
MAX_SEQ = 2**31 - 1  # event seq, order update ids: a 32-bit INTEGER column on PostgreSQL
MAX_TAG_ID = 999  # the map format's floor fiducial ids (protocol.map_parts.Fiducial)
ROBOT_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
LINK_PATH = "/api/v1/agents/{robot_id}/link"  # the dispatcher's WebSocket endpoint

# WebSocket close codes (RFC 6455 leaves 4000-4999 to applications); docs/agent-link.md.
CLOSE_NORMAL = 1000  # the agent said "offline", or the dispatcher let it go
CLOSE_GOING_AWAY = 1001  # the dispatcher is shutting down: reconnect with backoff
CLOSE_INTERNAL_ERROR = 1011  # the dispatcher could not apply an event: reconnect, replay it
CLOSE_PROTOCOL_ERROR = 4400  # no valid hello, or a hello for another robot
CLOSE_UNAUTHENTICATED = 4401  # no valid bearer token
CLOSE_FORBIDDEN = 4403  # valid token, but not an agent token of this robot
CLOSE_HEARTBEAT_TIMEOUT = 4408  # nothing received for the heartbeat timeout
CLOSE_REPLACED = 4409  # a newer link of the same robot took over
CLOSE_BY_DISPATCHER = 4410  # closed on purpose (the link's token was revoked)
FATAL_CLOSE_CODES = frozenset({CLOSE_PROTOCOL_ERROR, CLOSE_UNAUTHENTICATED, CLOSE_FORBIDDEN})

RobotId = Annotated[str, Field(pattern=ROBOT_ID_PATTERN, description="the robot's id")]
Identifier = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,63}$")]
Reason = Annotated[str, Field(min_length=1, max_length=500)]
CoordinateM = Annotated[float, Field(ge=-MAX_COORD_M, le=MAX_COORD_M)]
DistanceM = Annotated[float, Field(ge=0, le=MAX_DISTANCE_M)]
YawRad = Annotated[float, Field(ge=-MAX_YAW_RAD, le=MAX_YAW_RAD)]
SeqNumber = Annotated[int, Field(ge=0, le=MAX_SEQ)]
XY = tuple[CoordinateM, CoordinateM]

DriveMode = Literal["standalone", "towing"]
RobotMode = Literal["standalone", "towing", "docking", "idle"]
NodeActionType = Literal["dock", "undock", "charge", "stop"]
InstantActionType = Literal["pause", "resume", "cancel", "estop", "release_estop", "retry_docking"]
EventKind = Literal[
    "arrived",
    "docked",
    "dock_failed",
    "dock_blocked",
    "undocked",
    "lane_lost",
    "coupling_fault",
    "completed",
    "order_failed",
    "cancelled",
]
OrderStatus = Literal["executing", "paused", "finished", "failed", "cancelled"]
EVENTS_NEEDING_REASON: frozenset[str] = frozenset({"dock_failed", "dock_blocked", "order_failed"})


class _Part(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# -- shared parts -----------------------------------------------------------------------


class Pose(_Part):
    """A pose in the global frame G (metres, radians, yaw counter-clockwise from +x)."""

    x_m: CoordinateM
    y_m: CoordinateM
    yaw_rad: YawRad


class Point(_Part):
    """A point on the floor in the global frame G (metres)."""

    x_m: CoordinateM
    y_m: CoordinateM


class OrderProgress(_Part):
    """How far the agent got with an order: the VDA 5050 lastNode plus distance on the edge."""

    order_id: Identifier
    order_update_id: SeqNumber
    last_node_index: int = Field(
        ge=0, lt=MAX_NODES, description="index in order.nodes of the last node reached"
    )
    last_node_id: Identifier
    edge_distance_done_m: DistanceM = Field(default=0.0, description="driven along the next edge")
    status: OrderStatus = "executing"


class TurnHint(_Part):
    s_m: float = Field(
        ge=-MAX_DISTANCE_M,
        le=MAX_DISTANCE_M,
        description="arc length on the edge's lane where the hint applies",
    )
    turn: Literal["left", "right", "straight"]


class NodePosition(_Part):
    x_m: CoordinateM
    y_m: CoordinateM
    yaw_rad: float | None = Field(default=None, description="required heading (stations only)")
    lane_id: str = Field(min_length=1, max_length=64)
    s_m: DistanceM = Field(description="arc length of the node on that lane")


class NodeAction(_Part):
    action_id: Identifier
    action_type: NodeActionType
    wheelchair_model: str | None = Field(default=None, max_length=64, description="dock only")
    duration_s: float = Field(default=0.0, ge=0, le=3600, description="stop only: how long to wait")


class OrderNode(_Part):
    node_id: Identifier
    sequence_id: int = Field(
        ge=0, lt=2 * MAX_NODES, description="2 * index: nodes even, edges odd (VDA 5050)"
    )
    kind: Literal["start", "transfer", "station"]
    station: str | None = Field(
        default=None, max_length=64, description="station name (kind station)"
    )
    position: NodePosition
    actions: list[NodeAction] = Field(default_factory=list, max_length=MAX_ACTIONS_PER_NODE)
    released: bool = Field(
        default=True,
        description="in the order's base (VDA 5050): the robot may drive to it; the horizon "
        "(released false) is shown, not driven: the robot waits at the last released node",
    )

    @model_validator(mode="after")
    def _station_named(self) -> OrderNode:
        if self.kind == "station" and not self.station:
            raise ValueError("station: a station node needs its station name")
        return self


class OrderEdge(_Part):
    """Follow one lane from ``start_s_m`` to ``end_s_m`` (direction +1 along its polyline)."""

    edge_id: Identifier
    sequence_id: int = Field(ge=1, lt=2 * MAX_NODES)
    start_node_id: Identifier
    end_node_id: Identifier
    lane_id: str = Field(min_length=1, max_length=64)
    color: str = Field(min_length=1, max_length=32)
    direction: Literal[1, -1]
    start_s_m: DistanceM
    end_s_m: DistanceM
    distance_m: DistanceM
    drive_mode: DriveMode
    max_speed_mps: float | None = Field(default=None, gt=0, le=MAX_SPEED_MPS)
    turns: list[TurnHint] = Field(default_factory=list, max_length=MAX_TURNS_PER_EDGE)
    trajectory: list[XY] = Field(
        default_factory=list,
        max_length=MAX_TRAJECTORY_POINTS,
        description="lane centre points in G from start to end, for progress and display",
    )
    released: bool = Field(
        default=True, description="in the order's base: the robot may drive it (VDA 5050)"
    )

    @model_validator(mode="after")
    def _consistent(self) -> OrderEdge:
        span = self.end_s_m - self.start_s_m
        if abs(abs(span) - self.distance_m) > 0.02:
            raise ValueError(
                f"distance_m: {self.distance_m} != |end_s_m - start_s_m| = {abs(span):.3f}"
            )
        if span * self.direction < -1e-9:
            raise ValueError(f"direction: {self.direction} disagrees with start_s_m -> end_s_m")
        return self


class ErrorEntry(_Part):
    code: Identifier
    level: Literal["warning", "fatal"]
    message: Reason
