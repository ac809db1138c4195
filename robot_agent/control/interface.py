"""The values every lane-tracking controller shares, and the ``Controller`` protocol.

A controller turns the estimated pose and the target (waypoints in G with their
lane directions, or the lane seen in the camera frame C1) into a
``ChassisCommand``. The speed it moves at is granted by the speed profile
(``TrackingTarget.speed_mps``); yaw-rate limits, allocation and wheel saturation
are applied afterwards, identically for every controller (``tracker.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from protocol.geometry import FloatArray, Pose2D
from robot_agent.settings import CONTROLLER_NAMES, ControllerName

__all__ = [
    "CONTROLLER_NAMES",
    "ChassisCommand",
    "Controller",
    "ControllerName",
    "DriveMode",
    "LaneObservation",
    "TrackingState",
    "TrackingTarget",
]

DriveMode = Literal["towing", "standalone"]


@dataclass(frozen=True, slots=True)
class LaneObservation:
    """The lane centreline near the bottom of the bird's-eye view, in C1 metres.

    ``offset_m`` is the lateral position (C1 y, left positive) of the centreline
    at ``ahead_m`` in front of the camera; ``angle_rad`` its direction relative
    to C1's x axis (counter-clockwise positive).
    """

    ahead_m: float
    offset_m: float
    angle_rad: float
    straight: bool = False  # the view holds one straight piece and no corner is being rounded


@dataclass(frozen=True, slots=True)
class TrackingState:
    """What the agent believes about itself: estimated poses in G and its speed.

    ``chair_pose`` is G_T_W of the docked wheelchair in towing mode, None when
    standalone. ``speed_mps`` is the measured forward speed of the reference
    point (the W origin when towing, the robot centre otherwise).
    """

    robot_pose: Pose2D
    chair_pose: Pose2D | None
    speed_mps: float

    @property
    def mode(self) -> DriveMode:
        return "standalone" if self.chair_pose is None else "towing"

    @property
    def reference_pose(self) -> Pose2D:
        """The point the controllers steer: the wheelchair axle, or the robot centre."""
        return self.robot_pose if self.chair_pose is None else self.chair_pose

    @property
    def l_v_m(self) -> float:
        """x of the robot centre in W (0 standalone): the towing bicycle's wheelbase."""
        if self.chair_pose is None:
            return 0.0
        return self.chair_pose.inverse().compose(self.robot_pose).x_m


@dataclass(frozen=True, slots=True)
class TrackingTarget:
    """Waypoints in G with the lane direction at each, the current target, the speed.

    ``index`` is the waypoint the paper's controller steers toward (Algorithm 1's
    i, zero-based); ``speed_mps`` is what the speed profile granted this step.
    ``lane`` is the camera-frame observation the visual servo uses.
    """

    waypoints_g: FloatArray
    lane_yaw_rad: FloatArray
    index: int
    speed_mps: float
    lane: LaneObservation | None = None

    def __post_init__(self) -> None:
        pts = np.asarray(self.waypoints_g, dtype=np.float64)
        yaws = np.asarray(self.lane_yaw_rad, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"waypoints_g must have shape (N, 2), got {pts.shape}")
        if yaws.shape != (pts.shape[0],):
            raise ValueError(
                f"lane_yaw_rad must have one entry per waypoint ({pts.shape[0]}), got {yaws.shape}"
            )
        if pts.shape[0] and not 0 <= self.index < pts.shape[0]:
            raise ValueError(f"index {self.index} is outside the {pts.shape[0]} waypoints")
        object.__setattr__(self, "waypoints_g", pts)
        object.__setattr__(self, "lane_yaw_rad", yaws)

    @property
    def count(self) -> int:
        return int(self.waypoints_g.shape[0])

    @property
    def point(self) -> FloatArray:
        return self.waypoints_g[self.index]

    @property
    def yaw_rad(self) -> float:
        return float(self.lane_yaw_rad[self.index])


@dataclass(frozen=True, slots=True)
class ChassisCommand:
    """What a controller asks of the chassis, before the shared limits.

    Towing: the wheelchair's c_w = (speed_mps, yaw_rate_radps); ``course_rad``
    is 0 because the chair can only roll forward. Standalone: the robot centre
    moves at ``speed_mps`` in the direction ``course_rad`` of the robot frame
    (0 = forward, pi/2 = sideways left) while yawing at ``yaw_rate_radps``.
    """

    speed_mps: float
    yaw_rate_radps: float
    course_rad: float = 0.0
    heading_error_rad: float = 0.0  # diagnostics: what the controller was correcting
    cross_track_m: float = 0.0


class Controller(Protocol):
    """A lane-tracking law; the harness swaps them on the same targets and limits."""

    @property
    def name(self) -> ControllerName: ...

    @property
    def uses_waypoints(self) -> bool:
        """False for the visual servo, which steers from ``TrackingTarget.lane`` only."""
        ...

    def compute(self, state: TrackingState, target: TrackingTarget, dt_s: float) -> ChassisCommand:
        """One control step; ``dt_s`` is the time since the previous step."""
        ...
