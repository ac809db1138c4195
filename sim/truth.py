"""Ground truth for reports and tests only; the agent never sees any of it.

Poses, the signed cross-track error to a lane's true centreline, the
wheelchair seat's lateral acceleration and jerk (the robot centre's when
standalone), and the slips. Acceleration is the finite difference of the
tracked point's velocity in G, low-pass filtered with ``FILTER_TAU_S`` (a seated
body does not feel the 10 ms steps of a rate-limited motor as a 100 m/s^3
spike); jerk is the finite difference of that filtered acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from protocol.geometry import Pose2D, project_onto_polyline
from protocol.hospital_map import Lane
from sim.pose_sensor import PoseSensor
from sim.robot_body import RobotBody
from sim.towing import Coupling
from sim.wheelchair import Wheelchair

FILTER_TAU_S = 0.05  # [s] low-pass on acceleration before differentiating to jerk
TrackPoint = Literal["reference", "robot", "chair", "seat"]


def cross_track_error_m(lane: Lane, x_m: float, y_m: float) -> float:
    """Signed distance to the lane centreline, positive left of its travel direction."""
    dist, _, _ = project_onto_polyline(lane.centreline, np.array([x_m, y_m]))
    return dist


@dataclass(frozen=True, slots=True)
class MotionSample:
    """Motion of the tracked point (the seat when towing, else the robot centre)."""

    t_s: float
    point: Literal["seat", "robot"]
    speed_mps: float
    longitudinal_accel_mps2: float
    lateral_accel_mps2: float  # positive to the left of the heading
    jerk_mps3: float  # magnitude of d(acceleration)/dt
    chair_slip_mps: float  # sideways push on the main axle (0 unless towing)
    slip_integral_m: float  # the coupling's leaky slip integral
    wheel_slip_mps: float  # mecanum rim-speed mismatch
    towing: bool


class MotionTracker:
    """Per-robot acceleration and jerk of the tracked point, updated every step."""

    def __init__(self, dt_s: float) -> None:
        self._dt_s = dt_s
        self._alpha = dt_s / (FILTER_TAU_S + dt_s)
        self._v = (0.0, 0.0)
        self._a = (0.0, 0.0)
        self._jerk = 0.0
        self._heading = 0.0
        self._point: Literal["seat", "robot"] = "robot"

    def update(
        self, velocity_g: tuple[float, float], heading_rad: float, point: Literal["seat", "robot"]
    ) -> None:
        """Feed the tracked point's velocity in G; switching points restarts the history."""
        if point != self._point:
            self._point, self._v, self._a, self._jerk = point, velocity_g, (0.0, 0.0), 0.0
        dt, alpha = self._dt_s, self._alpha
        raw = ((velocity_g[0] - self._v[0]) / dt, (velocity_g[1] - self._v[1]) / dt)
        a = (self._a[0] + alpha * (raw[0] - self._a[0]), self._a[1] + alpha * (raw[1] - self._a[1]))
        self._jerk = math.hypot(a[0] - self._a[0], a[1] - self._a[1]) / dt
        self._v, self._a, self._heading = velocity_g, a, heading_rad

    def sample(
        self, t_s: float, *, chair_slip_mps: float, slip_integral_m: float, wheel_slip_mps: float
    ) -> MotionSample:
        c, s = math.cos(self._heading), math.sin(self._heading)
        ax, ay = self._a
        return MotionSample(
            t_s=t_s,
            point=self._point,
            speed_mps=math.hypot(*self._v),
            longitudinal_accel_mps2=c * ax + s * ay,
            lateral_accel_mps2=-s * ax + c * ay,
            jerk_mps3=self._jerk,
            chair_slip_mps=chair_slip_mps,
            slip_integral_m=slip_integral_m,
            wheel_slip_mps=wheel_slip_mps,
            towing=self._point == "seat",
        )


class _TrueRobot(Protocol):
    """What the truth reads of one simulated robot (``sim.world.SimRobot``)."""

    @property
    def body(self) -> RobotBody: ...
    @property
    def pose_sensor(self) -> PoseSensor: ...
    @property
    def tracker(self) -> MotionTracker: ...
    @property
    def coupling(self) -> Coupling | None: ...


class TruthSource(Protocol):
    """What the truth reads of the world (``sim.world.World``); a protocol, so this
    module does not depend on the world that owns its tracker."""

    @property
    def t_s(self) -> float: ...
    def robot(self, robot_id: str) -> _TrueRobot: ...
    def wheelchair(self, chair_id: str) -> Wheelchair: ...
    def lane(self, lane_id: str) -> Lane: ...


class GroundTruth:
    """Read-only truth about a ``World`` (``world.truth``), for reports and tests."""

    def __init__(self, world: TruthSource) -> None:
        self._world = world

    def robot_pose(self, robot_id: str) -> Pose2D:
        return self._world.robot(robot_id).body.pose2d()

    def chair_pose(self, chair_id: str) -> Pose2D:
        return self._world.wheelchair(chair_id).pose2d()

    def towed_chair(self, robot_id: str) -> str | None:
        coupling = self._world.robot(robot_id).coupling
        return coupling.chair.chair_id if coupling is not None else None

    def motion(self, robot_id: str) -> MotionSample:
        robot = self._world.robot(robot_id)
        coupling = robot.coupling
        return robot.tracker.sample(
            self._world.t_s,
            chair_slip_mps=coupling.slip_mps if coupling else 0.0,
            slip_integral_m=coupling.slip_integral_m if coupling else 0.0,
            wheel_slip_mps=robot.body.wheel_slip_mps(),
        )

    def pose_sensor_error(self, robot_id: str) -> tuple[float, float]:
        """(position m, yaw rad) error of the T265 estimate, without read-out noise."""
        return self._world.robot(robot_id).pose_sensor.estimate_error()

    def cross_track_error_m(
        self, robot_id: str, lane_id: str, *, point: TrackPoint = "reference"
    ) -> float:
        """Signed cross-track error of a point to the lane's true centreline.

        ``reference`` is what the controller steers (DESIGN.md): the wheelchair's W
        origin when towing, the robot centre when standalone.
        """
        lane = self._world.lane(lane_id)
        x, y = self.point_xy(robot_id, point)
        return cross_track_error_m(lane, x, y)

    def point_xy(self, robot_id: str, point: TrackPoint) -> tuple[float, float]:
        robot = self._world.robot(robot_id)
        coupling = robot.coupling
        if point == "robot" or (point == "reference" and coupling is None):
            return robot.body.pose[0], robot.body.pose[1]
        if coupling is None:
            raise ValueError(f"point={point!r}: robot {robot_id!r} is not towing a wheelchair")
        chair = coupling.chair
        if point == "seat":
            xy = chair.pose2d().apply(np.array([chair.seat_point_w()]))[0]
            return float(xy[0]), float(xy[1])
        return chair.pose[0], chair.pose[1]
