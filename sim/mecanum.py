"""Mecanum-wheel kinematics derived from the wheel geometry (paper Eq. 1, DESIGN.md).

Each wheel i sits at (x_i, y_i) in the robot frame R, rolls along R's x axis and
carries free rollers; the roller touching the floor has its axis at angle
alpha_i from R's x axis (seen from above). The roller spins freely about that
axis, so the contact point may slide freely *perpendicular* to it, while the
velocity component *along* the roller axis is carried rigidly by the rim:

    v_i . n_i = R_w * omega_i * (e_x . n_i),   n_i = (cos alpha_i, sin alpha_i)

With the contact-point velocity v_i = (vx - wz*y_i, vy + wz*x_i) this gives one
row of the inverse kinematics Omega = M xdot_R:

    omega_i = (vx + tan(alpha_i) vy + (x_i tan(alpha_i) - y_i) wz) / R_w

The X configuration (DESIGN.md) has alpha = -45 deg at FL and RR and +45 deg at
FR and RL: the free-rolling directions then point at the platform centre. The
derivation reproduces DESIGN.md's rows w1 = (vx - vy - L wz)/R_w, ... with
L = l_x + l_y; ``tests/sim/test_mecanum.py`` asserts the equality, so this
module independently checks the agent's hand-written M.

Forward kinematics is the least-squares inverse, xdot_R = M+ Omega; four wheel
speeds that no rigid twist explains leave a residual Omega - M M+ Omega, the
wheel slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray
from protocol.robot import MecanumSpec

Twist = tuple[float, float, float]  # (vx [m/s], vy [m/s], wz [rad/s]) in R
Wheels = tuple[float, float, float, float]  # [rad/s], order 1 FL, 2 FR, 3 RL, 4 RR

ROLLER_ANGLE_RAD = math.radians(45.0)  # [rad] roller axis vs wheel rolling direction


@dataclass(frozen=True, slots=True)
class MecanumWheel:
    """One wheel: hub position in R and the floor roller's axis angle from R's x."""

    name: str
    x_m: float
    y_m: float
    roller_axis_rad: float


def x_configuration(spec: MecanumSpec) -> tuple[MecanumWheel, ...]:
    """The four wheels in DESIGN.md order (1 FL, 2 FR, 3 RL, 4 RR), X configuration."""
    lx, ly, a = spec.half_wheelbase_m, spec.half_track_m, ROLLER_ANGLE_RAD
    return (
        MecanumWheel("front_left", lx, ly, -a),
        MecanumWheel("front_right", lx, -ly, a),
        MecanumWheel("rear_left", -lx, ly, a),
        MecanumWheel("rear_right", -lx, -ly, -a),
    )


def wheel_row(wheel: MecanumWheel, wheel_radius_m: float) -> FloatArray:
    """Row i of M: omega_i = (vx + tan(a) vy + (x tan(a) - y) wz) / R_w (see module doc)."""
    tan_a = math.tan(wheel.roller_axis_rad)
    return np.array([1.0, tan_a, wheel.x_m * tan_a - wheel.y_m]) / wheel_radius_m


def wheel_jacobian(spec: MecanumSpec) -> FloatArray:
    """The 4x3 matrix M of Omega = M xdot_R (paper Eq. 1), built from the geometry."""
    return np.vstack([wheel_row(w, spec.wheel_radius_m) for w in x_configuration(spec)])


def inverse_kinematics(m: FloatArray, twist: FloatArray) -> FloatArray:
    """Omega = M xdot_R: the wheel speeds (rad/s) that realise a body twist."""
    return np.asarray(m @ np.asarray(twist, dtype=np.float64), dtype=np.float64)


def forward_kinematics(m: FloatArray, wheels_radps: FloatArray) -> tuple[FloatArray, FloatArray]:
    """xdot_R = M+ Omega and the residual Omega - M xdot_R (zero for consistent wheels)."""
    omega = np.asarray(wheels_radps, dtype=np.float64)
    twist = np.linalg.pinv(m) @ omega
    return twist, omega - m @ twist


class MecanumKinematics:
    """M and M+ precomputed as plain floats: the simulator's per-step fast path.

    A 4x3 product in pure Python costs about a microsecond; a numpy call costs
    more than that in overhead alone, so the hot path avoids numpy.
    """

    def __init__(self, spec: MecanumSpec) -> None:
        self.spec = spec
        self.m = wheel_jacobian(spec)
        self.m_pinv = np.linalg.pinv(self.m)
        self._m = tuple(tuple(float(v) for v in row) for row in self.m)
        self._p = tuple(tuple(float(v) for v in row) for row in self.m_pinv)
        self._radius_m = spec.wheel_radius_m

    def wheels(self, vx: float, vy: float, wz: float) -> Wheels:
        """Omega = M xdot_R."""
        m = self._m
        return (
            m[0][0] * vx + m[0][1] * vy + m[0][2] * wz,
            m[1][0] * vx + m[1][1] * vy + m[1][2] * wz,
            m[2][0] * vx + m[2][1] * vy + m[2][2] * wz,
            m[3][0] * vx + m[3][1] * vy + m[3][2] * wz,
        )

    def twist(self, w: Wheels) -> Twist:
        """xdot_R = M+ Omega (least squares for inconsistent wheel speeds)."""
        p = self._p
        return (
            p[0][0] * w[0] + p[0][1] * w[1] + p[0][2] * w[2] + p[0][3] * w[3],
            p[1][0] * w[0] + p[1][1] * w[1] + p[1][2] * w[2] + p[1][3] * w[3],
            p[2][0] * w[0] + p[2][1] * w[1] + p[2][2] * w[2] + p[2][3] * w[3],
        )

    def slip_mps(self, w: Wheels, twist: Twist) -> float:
        """RMS rim-speed mismatch R_w * |Omega - M xdot_R| / 2 between wheels and body.

        Zero when the body moves as the wheels roll; with ``twist = M+ Omega`` it is
        the part of the wheel speeds no rigid motion explains (wheels fighting).
        """
        ideal = self.wheels(*twist)
        sq = sum((a - b) ** 2 for a, b in zip(w, ideal, strict=True))
        return self._radius_m * math.sqrt(sq / 4.0)
