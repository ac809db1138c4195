"""Ground truth for reports and tests only; the agent never sees any of it.

Poses, the signed cross-track error to a lane's true centreline, the
wheelchair seat's lateral acceleration and jerk (the robot centre's when
standalone), and the slips. Acceleration is the tracked point's change of
velocity in G over the last ``WINDOW_S``, and jerk the change of that
acceleration over the window before. A seated body does not feel the steps of
a motor commanded at 50 Hz and simulated at 100 Hz as jerk: the velocity then
climbs in stairs (a step every other simulation step), whose raw differences
alternate between twice the acceleration and none. A first-order low-pass on
them still read a steady 0.5 m/s^2 as 9 m/s^3; a window holding whole command
periods (10, 20, 50 and 100 ms all divide 0.1 s) reads it as 0.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from protocol.geometry import Pose2D, project_onto_polyline
from protocol.hospital_map import Lane
from sim.pose_sensor import PoseSensor
from sim.robot_body import RobotBody
from sim.towing import Coupling
from sim.wheelchair import Wheelchair

WINDOW_S = 0.1  # [s] the differences of velocity and acceleration are taken over this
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
        self._n = max(1, round(WINDOW_S / dt_s))  # steps in a window
        self._vs: deque[tuple[float, float]] = deque(maxlen=self._n + 1)
        self._accels: deque[tuple[float, float]] = deque(maxlen=self._n + 1)
        self._a = (0.0, 0.0)
        self._jerk = 0.0
        self._heading = 0.0
        self._point: Literal["seat", "robot"] = "robot"

    def update(
        self, velocity_g: tuple[float, float], heading_rad: float, point: Literal["seat", "robot"]
    ) -> None:
        """Feed the tracked point's velocity in G; switching points restarts the history."""
        if point != self._point or not self._vs:
            self._point, self._a, self._jerk = point, (0.0, 0.0), 0.0
            self._vs.clear()
            self._accels.clear()
        self._vs.append(velocity_g)
        self._heading = heading_rad
        if len(self._vs) < 2:
            return
        self._a = _rate(self._vs, self._dt_s)
        self._accels.append(self._a)
        self._jerk = math.hypot(*_rate(self._accels, self._dt_s)) if len(self._accels) > 1 else 0.0

    def sample(
        self, t_s: float, *, chair_slip_mps: float, slip_integral_m: float, wheel_slip_mps: float
    ) -> MotionSample:
        c, s = math.cos(self._heading), math.sin(self._heading)
        ax, ay = self._a
        return MotionSample(
            t_s=t_s,
            point=self._point,
            speed_mps=math.hypot(*self._vs[-1]) if self._vs else 0.0,
            longitudinal_accel_mps2=c * ax + s * ay,
            lateral_accel_mps2=-s * ax + c * ay,
            jerk_mps3=self._jerk,
            chair_slip_mps=chair_slip_mps,
            slip_integral_m=slip_integral_m,
            wheel_slip_mps=wheel_slip_mps,
            towing=self._point == "seat",
        )


def _rate(history: deque[tuple[float, float]], dt_s: float) -> tuple[float, float]:
    """Change per second from the oldest to the newest of ``history`` (a window at most)."""
    (x0, y0), (x1, y1) = history[0], history[-1]
    span_s = (len(history) - 1) * dt_s
    return (x1 - x0) / span_s, (y1 - y0) / span_s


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
