"""Standalone holonomic point-to-pose moves: the docking approach and moves to a pose.

Without a chair the mecanum platform controls x, y and yaw independently, so the
position and the heading are regulated separately. With e = p_goal - p in G and
e_psi = wrap(psi_goal - psi):

    speed  = min(k_p |e|, sqrt(2 a_max |e|), v_max)        along e / |e|
    wz     = sign(e_psi) min(k_psi |e_psi|, sqrt(2 alpha_max |e_psi|), wz_max)

The square-root terms are braking envelopes: the command can always be stopped
within the acceleration limit before the goal, so the move does not overshoot.
The translation is steered in G (a straight line however the robot turns) and
rotated into R for the wheels. Backing up (negative x in R, e.g. onto the
wheelchair's casters at the end of the docking approach) is capped at a lower
speed. Acceleration limits apply to the change of the G velocity vector and of wz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from robot_agent.control.limits import rate_limit
from robot_agent.settings import AgentSettings


@dataclass(frozen=True, slots=True)
class PoseLimits:
    """Gains and limits of a point-to-pose move (from ``AgentSettings.pose_*``)."""

    position_gain_per_s: float
    yaw_gain_per_s: float
    speed_max_mps: float
    reverse_speed_max_mps: float
    accel_max_mps2: float
    yaw_rate_max_radps: float
    yaw_accel_max_radps2: float
    position_tolerance_m: float
    yaw_tolerance_rad: float

    @classmethod
    def from_settings(cls, s: AgentSettings) -> PoseLimits:
        return cls(
            position_gain_per_s=s.pose_position_gain_per_s,
            yaw_gain_per_s=s.pose_yaw_gain_per_s,
            speed_max_mps=s.pose_speed_max_mps,
            reverse_speed_max_mps=s.pose_reverse_speed_max_mps,
            accel_max_mps2=s.pose_accel_max_mps2,
            yaw_rate_max_radps=s.pose_yaw_rate_max_radps,
            yaw_accel_max_radps2=s.pose_yaw_accel_max_radps2,
            position_tolerance_m=s.pose_position_tolerance_m,
            yaw_tolerance_rad=s.pose_yaw_tolerance_rad,
        )


@dataclass(frozen=True, slots=True)
class PoseStep:
    """One step of a move: the body twist, the remaining error, and whether it is done."""

    twist: FloatArray  # (vx_mps, vy_mps, wz_radps) in R
    velocity_g: FloatArray  # (2,) translation in G, fed back as the next step's previous
    distance_m: float
    yaw_error_rad: float
    reached: bool


def pose_error(pose: Pose2D, goal: Pose2D) -> tuple[FloatArray, float]:
    """(goal position minus position in G, wrapped yaw error)."""
    return (
        np.array([goal.x_m - pose.x_m, goal.y_m - pose.y_m]),
        wrap_angle(goal.yaw_rad - pose.yaw_rad),
    )


def translation_command(error_g: FloatArray, yaw_rad: float, limits: PoseLimits) -> FloatArray:
    """The G velocity toward the goal: proportional, braking-envelope and speed capped."""
    distance = float(np.hypot(error_g[0], error_g[1]))
    if distance == 0.0:
        return np.zeros(2)
    speed = min(
        limits.position_gain_per_s * distance,
        math.sqrt(2.0 * limits.accel_max_mps2 * distance),
        limits.speed_max_mps,
    )
    velocity = error_g / distance * speed
    backward = -(math.cos(yaw_rad) * velocity[0] + math.sin(yaw_rad) * velocity[1])
    if backward > limits.reverse_speed_max_mps:  # reversing: cap the backward component
        velocity = velocity * (limits.reverse_speed_max_mps / backward)
    return velocity


def yaw_command(yaw_error_rad: float, limits: PoseLimits) -> float:
    """wz toward the goal heading with the same proportional / envelope / cap structure."""
    magnitude = min(
        limits.yaw_gain_per_s * abs(yaw_error_rad),
        math.sqrt(2.0 * limits.yaw_accel_max_radps2 * abs(yaw_error_rad)),
        limits.yaw_rate_max_radps,
    )
    return math.copysign(magnitude, yaw_error_rad)


def point_to_pose_step(
    pose: Pose2D,
    goal: Pose2D,
    previous_velocity_g: FloatArray,
    previous_wz_radps: float,
    dt_s: float,
    limits: PoseLimits,
) -> PoseStep:
    """One control step of a holonomic move; zero twist once within both tolerances."""
    error_g, yaw_error = pose_error(pose, goal)
    distance = float(np.hypot(error_g[0], error_g[1]))
    if distance <= limits.position_tolerance_m and abs(yaw_error) <= limits.yaw_tolerance_rad:
        return PoseStep(np.zeros(3), np.zeros(2), distance, yaw_error, True)
    wanted = translation_command(error_g, pose.yaw_rad, limits)
    change = wanted - np.asarray(previous_velocity_g, dtype=np.float64)
    step = limits.accel_max_mps2 * dt_s
    norm = float(np.hypot(change[0], change[1]))
    velocity = wanted if norm <= step else previous_velocity_g + change * (step / norm)
    wz = rate_limit(
        yaw_command(yaw_error, limits), previous_wz_radps, limits.yaw_accel_max_radps2, dt_s
    )
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    twist = np.array([c * velocity[0] + s * velocity[1], -s * velocity[0] + c * velocity[1], wz])
    return PoseStep(twist, np.asarray(velocity, dtype=np.float64), distance, yaw_error, False)


class PointToPoseController:
    """Holds the previous command between steps of one move."""

    def __init__(self, limits: PoseLimits) -> None:
        self.limits = limits
        self._velocity_g = np.zeros(2)
        self._wz = 0.0

    def reset(self) -> None:
        self._velocity_g, self._wz = np.zeros(2), 0.0

    def step(self, pose: Pose2D, goal: Pose2D, dt_s: float) -> PoseStep:
        out = point_to_pose_step(pose, goal, self._velocity_g, self._wz, dt_s, self.limits)
        self._velocity_g, self._wz = out.velocity_g, float(out.twist[2])
        return out
