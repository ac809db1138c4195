"""Towing-mode control allocation: the wheelchair command c_w to the robot twist.

When docked, R is parallel to the wheelchair frame W and the robot centre sits
at (l_v, 0) in W (DESIGN.md, "Frames and symbols"). The main wheels forbid any
lateral velocity of the W origin, so the instantaneous centre of rotation lies
on the main axle line at (0, l_h) with l_h = v_w / omega_w. With
c_w = (v_w, omega_w), the paper's Eq. 8 becomes

    xdot_R = A c_w,   A = [[1, 0], [0, l_v], [0, 1]]

i.e. vx = v_w, vy = l_v omega_w, wz = omega_w. The paper prints
A = [[0, l_v], [1, 0], [0, 1]] with c_w = [omega_w, v_w]^T in its own frame
(x lateral, y forward); read literally that pairs l_v with omega_w in the wrong
slot, and its A holds only if c_w is read as (v_w, omega_w). The relation above,
in our frames, satisfies the no-slip constraint: the lateral velocity of the W
origin, vy - l_v wz, is identically zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, Pose2D


@dataclass(frozen=True, slots=True)
class TowingCommand:
    """The wheelchair command recovered from a robot twist, and how far off it is."""

    speed_mps: float  # v_w, forward speed of the W origin
    yaw_rate_radps: float  # omega_w
    axle_slip_mps: float  # vy - l_v wz: lateral velocity of the W origin (0 = no slip)


def allocation_matrix(l_v_m: float) -> FloatArray:
    """A (3x2) with xdot_R = A c_w (paper Eq. 8, corrected as in the module docstring)."""
    return np.array([[1.0, 0.0], [0.0, l_v_m], [0.0, 1.0]])


def towing_twist(speed_mps: float, yaw_rate_radps: float, l_v_m: float) -> FloatArray:
    """xdot_R = A (v_w, omega_w): the robot twist that moves the chair without slip."""
    return np.array([speed_mps, l_v_m * yaw_rate_radps, yaw_rate_radps])


def towing_command(twist: FloatArray, l_v_m: float) -> TowingCommand:
    """The least-squares c_w for a robot twist, with the constraint residual.

    A^T A = diag(1, 1 + l_v^2), so c_w = (vx, (l_v vy + wz) / (1 + l_v^2)); for a
    twist that satisfies the constraint this is exact and the residual is zero.
    """
    vx, vy, wz = np.asarray(twist, dtype=np.float64).reshape(3)
    yaw_rate = (l_v_m * vy + wz) / (1.0 + l_v_m * l_v_m)
    return TowingCommand(
        speed_mps=float(vx), yaw_rate_radps=float(yaw_rate), axle_slip_mps=float(vy - l_v_m * wz)
    )


def turning_radius_m(speed_mps: float, yaw_rate_radps: float) -> float:
    """l_h = v_w / omega_w, the ICR's offset along the main axle (inf when straight)."""
    if yaw_rate_radps == 0.0:
        return math.inf
    return speed_mps / yaw_rate_radps


def chair_pose_from_robot(robot_pose: Pose2D, l_v_m: float) -> Pose2D:
    """G_T_W of a docked chair: the W origin lies l_v behind the robot centre."""
    return robot_pose.compose(Pose2D(-l_v_m, 0.0, 0.0))


def robot_pose_from_chair(chair_pose: Pose2D, l_v_m: float) -> Pose2D:
    """G_T_R of the robot docked to a chair at G_T_W: l_v ahead along the chair's x."""
    return chair_pose.compose(Pose2D(l_v_m, 0.0, 0.0))
