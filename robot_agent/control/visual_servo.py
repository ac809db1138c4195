"""Image-centre visual servoing: keep the lane centred and straight in the camera image.

The baseline the paper says fails at 90 degree corners (Sec. 3.1): no waypoints,
no pose, only the lane centreline seen near the bottom of the bird's-eye view in
the camera frame C1, its lateral offset y_c (left positive) and angle theta_c.
The yaw rate steers both to zero, per metre travelled like the other laws:

    omega = v (k_y y_c + k_theta theta_c)

Linearised about the lane with the camera a metres ahead of the reference point,
y_c = -(e + a theta) and theta_c = -theta, so e'' + (k_y a + k_theta) e' + k_y e = 0
in distance: k_y sets the natural frequency (1/m), k_theta adds damping.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray
from robot_agent.control.interface import LaneObservation


def visual_servo_yaw_rate(
    lane: LaneObservation, speed_mps: float, *, offset_gain_per_m2: float, angle_gain_per_m: float
) -> float:
    """omega = v (k_y y_c + k_theta theta_c): turn toward the lane and along it."""
    return speed_mps * (offset_gain_per_m2 * lane.offset_m + angle_gain_per_m * lane.angle_rad)


def lane_observation_from_waypoints(waypoints_c1: FloatArray) -> LaneObservation:
    """The lane near the image bottom from the first two waypoints in C1 metres.

    The vision pipeline's first waypoint is the centre of the lowest lane row of the
    bird's-eye view (paper Sec. 3.1.2), so it is the lane point nearest the camera.
    """
    pts = np.asarray(waypoints_c1, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"waypoints_c1 needs at least two (x, y) points, got shape {pts.shape}")
    dx, dy = pts[1] - pts[0]
    return LaneObservation(
        ahead_m=float(pts[0, 0]), offset_m=float(pts[0, 1]), angle_rad=math.atan2(dy, dx)
    )
