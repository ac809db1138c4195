"""Standalone lane following with an independent heading (mecanum, no wheelchair).

Without a chair the platform is holonomic: the direction it translates in and the
direction it faces are separate. The translation follows the paper's blended
heading from the robot centre (blended_stanley.py, Eq. 6), so the course is

    chi = psi_2 + k wrap(psi_1 - psi_2),   course in R: wrap(chi - psi),

and the heading is steered toward the lane direction plus an optional offset
(0 faces along the lane; +-pi/2 drives along the lane sideways, the narrowest
cross-section the paper's Sec. 2.1.2 asks for in corridors):

    wz = k_psi wrap(psi_2 + offset - psi).
"""

from __future__ import annotations

import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from robot_agent.control.blended_stanley import desired_heading


def holonomic_course(
    robot_pose: Pose2D, waypoint_xy: FloatArray, lane_yaw_rad: float, blend_distance_m: float
) -> tuple[float, float]:
    """(course in R, d): the blended direction of travel relative to the robot's heading."""
    xy = np.array([robot_pose.x_m, robot_pose.y_m])
    chi, d = desired_heading(xy, waypoint_xy, lane_yaw_rad, blend_distance_m)
    return wrap_angle(chi - robot_pose.yaw_rad), d


def heading_rate(
    yaw_rad: float, lane_yaw_rad: float, *, gain_per_s: float, heading_offset_rad: float = 0.0
) -> float:
    """wz = k_psi wrap(psi_2 + offset - psi): face along the lane, independent of the course."""
    return gain_per_s * wrap_angle(lane_yaw_rad + heading_offset_rad - yaw_rad)
