"""The robot's true rigid body: pose in G, rate-limited wheel drive, exact SE(2) steps.

Each motor controller tracks its commanded speed on its own: the command is
clipped to the wheel speed limit and approached at most at the wheel
acceleration limit (MecanumSpec). The body twist is the least-squares twist of
the four actual wheel speeds, xdot_R = M+ Omega (paper Eq. 1 inverted); towing
may replace it by its constrained projection before the pose is integrated.
"""

from __future__ import annotations

import math

from protocol.geometry import Pose2D, wrap_angle
from protocol.robot import MecanumSpec
from sim.mecanum import MecanumKinematics, Twist, Wheels

Pose = tuple[float, float, float]  # (x [m], y [m], yaw [rad]) of a frame in G
SMALL_ANGLE_RAD = 1e-9  # below this |wz dt| the straight-line limit is exact to 1e-18


def integrate_twist(pose: Pose, twist: Twist, dt_s: float) -> Pose:
    """Exact SE(2) motion under a constant body twist for ``dt_s`` (the exponential map).

    With theta = wz dt, the displacement in the body frame at the step's start is
        dx = (vx sin(theta) - vy (1 - cos(theta))) / wz
        dy = (vx (1 - cos(theta)) + vy sin(theta)) / wz
    which tends to (vx dt, vy dt) as wz -> 0.
    """
    x, y, yaw = pose
    vx, vy, wz = twist
    theta = wz * dt_s
    if abs(theta) < SMALL_ANGLE_RAD:
        dx, dy = vx * dt_s, vy * dt_s
    else:
        s, c1 = math.sin(theta), 1.0 - math.cos(theta)
        dx = (vx * s - vy * c1) / wz
        dy = (vx * c1 + vy * s) / wz
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * dx - s * dy, y + s * dx + c * dy, wrap_angle(yaw + theta))


def compose(a: Pose, b: Pose) -> Pose:
    """``a * b`` for float-tuple poses (``Pose2D.compose`` without the object cost)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2]))


def relative(a: Pose, b: Pose) -> Pose:
    """``a^-1 * b``: frame b seen from frame a."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return (c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[2] - a[2]))


def _approach(current: float, target: float, max_step: float) -> float:
    if target > current + max_step:
        return current + max_step
    if target < current - max_step:
        return current - max_step
    return target


class RobotBody:
    """True state of one platform: pose of R in G, wheel speeds, distance driven."""

    def __init__(self, spec: MecanumSpec, pose: Pose2D) -> None:
        self.spec = spec
        self.kinematics = MecanumKinematics(spec)
        self.pose: Pose = (pose.x_m, pose.y_m, wrap_angle(pose.yaw_rad))
        self.wheel_radps: Wheels = (0.0, 0.0, 0.0, 0.0)
        self.command_radps: Wheels = (0.0, 0.0, 0.0, 0.0)
        self.twist: Twist = (0.0, 0.0, 0.0)  # applied twist of the last step, in R
        self.odometer_m = 0.0  # path length of the platform centre
        self.wheel_travel_m = 0.0  # mean rim distance the four wheels rolled (energy proxy)

    def command(self, wheel_radps: Wheels) -> None:
        """Set the four wheel speed targets, clipped to the motors' speed limit."""
        limit = self.spec.max_wheel_speed_radps
        self.command_radps = (
            max(-limit, min(limit, wheel_radps[0])),
            max(-limit, min(limit, wheel_radps[1])),
            max(-limit, min(limit, wheel_radps[2])),
            max(-limit, min(limit, wheel_radps[3])),
        )

    def update_wheels(self, dt_s: float) -> Twist:
        """Move each wheel toward its command within the acceleration limit.

        Returns the wheels' least-squares twist xdot_R = M+ Omega.
        """
        step = self.spec.max_wheel_accel_radps2 * dt_s
        w, c = self.wheel_radps, self.command_radps
        self.wheel_radps = (
            _approach(w[0], c[0], step),
            _approach(w[1], c[1], step),
            _approach(w[2], c[2], step),
            _approach(w[3], c[3], step),
        )
        w = self.wheel_radps
        rim_mps = self.spec.wheel_radius_m * (abs(w[0]) + abs(w[1]) + abs(w[2]) + abs(w[3])) / 4
        self.wheel_travel_m += rim_mps * dt_s
        return self.kinematics.twist(w)

    def integrate(self, twist: Twist, dt_s: float) -> float:
        """Advance the pose under ``twist`` for one step; returns the distance moved."""
        before = self.pose
        self.pose = integrate_twist(before, twist, dt_s)
        self.twist = twist
        moved = math.hypot(self.pose[0] - before[0], self.pose[1] - before[1])
        self.odometer_m += moved
        return moved

    def pose2d(self) -> Pose2D:
        return Pose2D(*self.pose)

    def wheel_slip_mps(self) -> float:
        """Rim-speed mismatch between the wheels and the motion the body made."""
        return self.kinematics.slip_mps(self.wheel_radps, self.twist)
