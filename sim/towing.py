"""Towing: the docked robot and chair as one rigid body under the main wheels' no-slip rule.

Once the Expander grips the casters, R is fixed in W (nominally R parallel to W
with the robot centre at (l_v, 0) in W, DESIGN.md). The chair's main wheels
cannot roll sideways, so the W origin has no velocity along W's y axis. For a
robot twist t = (vx, vy, wz) in R, with the W origin at p = (p_x, p_y) in R and
W yawed by phi in R, that velocity is

    v_lat = g . t,  g = (-sin phi, cos phi, p_x cos phi + p_y sin phi)      (1)

which for the nominal pose (p = (-l_v, 0), phi = 0) is vy - l_v wz: every
admissible twist is t = A c_w with A = [[1, 0], [0, l_v], [0, 1]] (the paper's
Eq. 8 in DESIGN.md's frames).

What the wheels ask for, t_w = M+ Omega, generally violates (1). The assembly
moves with the admissible twist closest to it in the wheel-slip metric

    t = argmin |M (t - t_w)|^2  s.t.  g . t = 0
      = t_w - W^-1 g (g . t_w) / (g^T W^-1 g),   W = M^T M              (2)

i.e. the motion that makes the mecanum rollers slip least (equal roller
friction on every wheel), the chair's main wheels being the hard constraint.
Plain least squares on t would weigh m/s against rad/s; M^T M puts both in
wheel rad/s. The residual v_lat = g . t_w is the slip: the speed at which the
drive tries to push the main axle along itself. It loads the pad grip; its
leaky integral (pad rubber relaxes with ``relax_time_s``) past ``slip_limit_m``
tears the casters out of the pads, a ``CouplingFault``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray
from sim.mecanum import MecanumKinematics, Twist
from sim.robot_body import Pose, compose, relative
from sim.wheelchair import Wheelchair

Matrix3 = tuple[tuple[float, float, float], ...]


@dataclass(frozen=True, slots=True)
class CouplingLimits:
    """How much sideways shove the pad grip takes before the casters tear out."""

    slip_limit_m: float = 0.10  # [m] leaky integral of |slip speed| that breaks the grip
    relax_time_s: float = 2.0  # [s] pad rubber recovery; sustained slip > 0.05 m/s breaks


@dataclass(frozen=True, slots=True)
class CouplingFault:
    """The coupling disengaged while towing; the chair stays behind at ``chair_pose``."""

    t_s: float
    robot_id: str
    chair_id: str
    reason: str
    slip_integral_m: float
    chair_x_m: float
    chair_y_m: float


@dataclass(frozen=True, slots=True)
class Undocked:
    """The pads released a chair normally; it stands where the robot left it."""

    t_s: float
    robot_id: str
    chair_id: str
    chair_x_m: float
    chair_y_m: float


def towing_allocation(l_v_m: float) -> FloatArray:
    """A of xdot_R = A c_w, c_w = (v_w, omega_w) (DESIGN.md, paper Eq. 8 corrected)."""
    return np.array([[1.0, 0.0], [0.0, l_v_m], [0.0, 1.0]])


def constraint_row(r_T_w: Pose) -> tuple[float, float, float]:
    """g of Eq. (1): the W origin's lateral velocity is g . t for robot twist t."""
    px, py, phi = r_T_w
    c, s = math.cos(phi), math.sin(phi)
    return (-s, c, px * c + py * s)


def axle_speed(r_T_w: Pose, twist: Twist) -> float:
    """Speed of the W origin along W's x (the main wheels' rolling direction)."""
    px, py, phi = r_T_w
    c, s = math.cos(phi), math.sin(phi)
    return c * twist[0] + s * twist[1] + (px * s - py * c) * twist[2]


def min_slip_metric_inv(kinematics: MecanumKinematics) -> Matrix3:
    """W^-1 = (M^T M)^-1 of Eq. (2), as plain floats."""
    w_inv = np.linalg.inv(kinematics.m.T @ kinematics.m)
    return tuple((float(r[0]), float(r[1]), float(r[2])) for r in w_inv)


def project_twist(
    twist: Twist, g: tuple[float, float, float], w_inv: Matrix3
) -> tuple[Twist, float]:
    """Eq. (2): the admissible twist nearest ``twist`` and the slip speed g . twist."""
    slip = g[0] * twist[0] + g[1] * twist[1] + g[2] * twist[2]
    wg = tuple(r[0] * g[0] + r[1] * g[1] + r[2] * g[2] for r in w_inv)
    gwg = g[0] * wg[0] + g[1] * wg[1] + g[2] * wg[2]
    k = slip / gwg
    return (twist[0] - wg[0] * k, twist[1] - wg[1] * k, twist[2] - wg[2] * k), slip


class Coupling:
    """A live robot-chair coupling: constrains the twist and watches the slip."""

    def __init__(
        self,
        robot_id: str,
        chair: Wheelchair,
        kinematics: MecanumKinematics,
        robot_pose: Pose,
        limits: CouplingLimits = CouplingLimits(),
    ) -> None:
        self.robot_id = robot_id
        self.chair = chair
        self.limits = limits
        self._w_inv = min_slip_metric_inv(kinematics)
        self.r_T_w: Pose = relative(robot_pose, chair.pose)
        self.slip_mps = 0.0
        self.slip_integral_m = 0.0
        chair.docked_to = robot_id

    def constrain(self, twist: Twist) -> Twist:
        """Project the wheels' twist onto the constraint; remember the slip speed.

        With the parking brakes on, the locked main wheels skid along the axle's
        travel direction too: that speed adds to the slip (the grip tears quickly).
        """
        projected, self.slip_mps = project_twist(twist, constraint_row(self.r_T_w), self._w_inv)
        if self.chair.brakes_on:
            self.slip_mps = math.hypot(self.slip_mps, axle_speed(self.r_T_w, projected))
        return projected

    def accumulate(self, dt_s: float) -> bool:
        """Integrate |slip| with pad relaxation; True once the grip limit is passed."""
        decay = math.exp(-dt_s / self.limits.relax_time_s)
        self.slip_integral_m = self.slip_integral_m * decay + abs(self.slip_mps) * dt_s
        return self.slip_integral_m > self.limits.slip_limit_m

    def carry_chair(self, robot_pose: Pose) -> None:
        """Place the chair rigidly where the robot takes it."""
        self.chair.pose = compose(robot_pose, self.r_T_w)

    def refresh(self, robot_pose: Pose) -> None:
        """Re-read the relative pose (the pads may have swung the chair a little)."""
        self.r_T_w = relative(robot_pose, self.chair.pose)

    def release(self) -> None:
        self.chair.docked_to = None

    def undocked(self, t_s: float) -> Undocked:
        x, y, _ = self.chair.pose
        return Undocked(t_s, self.robot_id, self.chair.chair_id, x, y)

    def fault(self, t_s: float) -> CouplingFault:
        x, y, _ = self.chair.pose
        how = (
            "dragged the braked main wheels"
            if self.chair.brakes_on
            else "pushed the main axle sideways"
        )
        reason = (
            f"casters tore out of the pads: the drive {how} at "
            f"{abs(self.slip_mps):.3f} m/s; slip integral {self.slip_integral_m:.3f} m passed "
            f"{self.limits.slip_limit_m:.3f} m; chair left at ({x:.2f}, {y:.2f})"
        )
        return CouplingFault(
            t_s, self.robot_id, self.chair.chair_id, reason, self.slip_integral_m, x, y
        )
