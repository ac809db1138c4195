"""Table rows -> public schemas, merged with the live telemetry of connected robots."""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

from protocol.states import RideStatus, RobotStatus
from server.db.models import AuditEntry, Ride, Robot
from server.schemas import (
    BlockedPublic,
    PosePublic,
    RideDetail,
    RideEventPublic,
    RidePublic,
    RobotPublic,
)
from server.services.commanded import Commanded

IMAGE_FIELDS = frozenset({"thumbnail_jpeg_b64", "mask_png_b64"})  # of LiveRobot.extras


@dataclass
class LiveRobot:
    """What the agent reported last; newer than the row, persisted every few seconds."""

    robot_id: str
    last_seen_at: datetime | None = None
    pose: tuple[float, float, float] | None = None  # (x [m], y [m], yaw [rad])
    battery_soc: float | None = None
    mode: str | None = None
    order_id: str | None = None  # the order the agent's last state (or hello) says it runs
    speed_mps: float | None = None
    cross_track_m: float | None = None
    persisted_monotonic: float = 0.0
    # (estopped, paused, fatal error codes) of the last state; None right after connecting
    flags: tuple[bool, bool, frozenset[str]] | None = None
    commanded: Commanded | None = None  # an operator's stop command not yet shown by a state
    resume_ride_id: int | None = None  # a towing ride whose order the agent lost
    signature: tuple[object, ...] | None = None  # of the last state acted on
    route: list[dict[str, Any]] = field(default_factory=list)  # current order's lanes
    extras: dict[str, Any] = field(default_factory=dict)  # last telemetry message
    docked_model: str | None = None
    # the robot's dock_blocked report while its docking waits for staff (None otherwise)
    docking_blocked: str | None = None
    retry_sent_monotonic: float = float("-inf")  # when staff last sent retry_docking
    blocked: BlockedPublic | None = None  # the agent's last ``blocked`` event, until it clears
    # a charge order on its way: the robot's states may show it before its charger is stored
    charge_order_id: str | None = None

    def telemetry_data(self, *, images: bool = True) -> dict[str, Any]:
        """The ``robot.telemetry`` event payload (dashboard fields, see web/models.py).

        ``images=False`` leaves out the camera thumbnail and lane mask (about 6 kB):
        a dashboard keeps the last ones it got, so they are sent only with the
        telemetry message that brought them, not with every 5 Hz state."""
        pose = self.pose
        data: dict[str, Any] = {
            "robot_id": self.robot_id,
            "pose": None if pose is None else {"x": pose[0], "y": pose[1], "yaw_rad": pose[2]},
            "mode": self.mode,
            "speed_mps": self.speed_mps,
            "cross_track_m": self.cross_track_m,
            "battery_soc": self.battery_soc,
            "route": self.route,
            "wheelchair": {"docked": self.mode == "towing", "model": self.docked_model},
            "blocked": None if self.blocked is None else self.blocked.model_dump(mode="json"),
        }
        data.update(
            {
                k: v
                for k, v in self.extras.items()
                if v is not None and (images or k not in IMAGE_FIELDS)
            }
        )
        return data


def ride_public(ride: Ride, *, docking_blocked: str | None = None) -> RidePublic:
    """``docking_blocked``: the robot's report while the ride's docking waits for staff
    (``server.services.docking_help``); kept only while the ride is docking."""
    return RidePublic(
        id=str(ride.id),
        status=RideStatus(ride.status),
        pickup=ride.pickup,
        destination=ride.destination,
        priority=ride.priority,  # type: ignore[arg-type]
        wheelchair_model=ride.wheelchair_model,
        patient_ref=ride.patient_ref,
        robot_id=ride.robot_id,
        failure_reason=ride.failure_reason,
        docking_blocked=docking_blocked if ride.status == RideStatus.DOCKING else None,
        created_at=ride.created_at,
        updated_at=ride.updated_at,
    )


def ride_detail(
    ride: Ride, events: list[AuditEntry], *, docking_blocked: str | None = None
) -> RideDetail:
    return RideDetail(
        **ride_public(ride, docking_blocked=docking_blocked).model_dump(),
        events=[
            RideEventPublic(
                at=e.at,
                from_status=None if e.from_status is None else RideStatus(e.from_status),
                to_status=RideStatus(e.to_status),
                actor=e.actor,
                reason=e.reason,
            )
            for e in events
        ],
    )


def robot_public(robot: Robot, live: LiveRobot | None, *, connected: bool) -> RobotPublic:
    """The row, overlaid with live values when the agent has reported since."""
    pose = live.pose if live and live.pose else _row_pose(robot)
    return RobotPublic(
        id=robot.id,
        name=robot.name,
        status=RobotStatus(robot.status),
        status_reason=robot.status_reason,
        connected=connected,
        battery_soc=_pick(live, "battery_soc", robot.battery_soc),
        pose=None if pose is None else PosePublic(x=pose[0], y=pose[1], yaw_rad=pose[2]),
        mode=_pick(live, "mode", robot.mode),
        speed_mps=_pick(live, "speed_mps", robot.speed_mps),
        cross_track_m=_pick(live, "cross_track_m", robot.cross_track_m),
        ride_id=None if robot.ride_id is None else str(robot.ride_id),
        last_seen_at=_pick(live, "last_seen_at", robot.last_seen_at),
        blocked=live.blocked if live is not None else None,
    )


def _row_pose(robot: Robot) -> tuple[float, float, float] | None:
    if robot.pose_x_m is None or robot.pose_y_m is None:
        return None
    return (robot.pose_x_m, robot.pose_y_m, robot.pose_yaw_rad or 0.0)


def _pick(live: LiveRobot | None, name: str, fallback: Any) -> Any:
    value = getattr(live, name) if live is not None else None
    return fallback if value is None else value
