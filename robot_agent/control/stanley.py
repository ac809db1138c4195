"""Classic Stanley steering (Hoffmann et al. 2007), the baseline the paper borrows its name from.

    delta = wrap(psi_path - psi) - atan(k e / (k_soft + v))

psi_path is the lane direction at the point of the path nearest the FRONT axle,
e that point's signed cross-track error (left of the lane positive, so a chair
left of the lane steers right), v the speed and k_soft a softening speed that
keeps the correction finite when v -> 0 (Hoffmann et al.'s low-speed fix).

Towing geometry as a bicycle: the wheelchair's main axle cannot steer, so the W
origin is the rear axle; the robot centre, l_v ahead, plays the front axle. Its
velocity in R is (v_w, l_v omega_w) (allocation.py), so its direction relative
to the chair's heading is delta with tan(delta) = l_v omega_w / v_w, and the
bicycle law applies unchanged: omega_w = v_w tan(delta) / l_v, wheelbase l_v.

Standalone (holonomic): the same delta is the robot centre's course relative to
its heading, i.e. it moves in direction psi_path - atan(k e / (k_soft + v)) of G
while its heading is steered separately (holonomic_follow.heading_rate).
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray, project_onto_polyline, wrap_angle


def stanley_steering_angle(
    heading_error_rad: float,
    cross_track_m: float,
    speed_mps: float,
    *,
    gain_per_s: float,
    softening_mps: float,
    max_steer_rad: float,
) -> float:
    """delta = psi_e - atan(k e / (k_soft + v)), clipped to +-max_steer_rad.

    ``heading_error_rad`` is psi_path - psi; ``cross_track_m`` is positive when
    the front axle is left of the lane.
    """
    correction = math.atan(gain_per_s * cross_track_m / (softening_mps + abs(speed_mps)))
    delta = wrap_angle(heading_error_rad) - correction
    return float(np.clip(delta, -max_steer_rad, max_steer_rad))


def towing_yaw_rate(steer_rad: float, speed_mps: float, l_v_m: float) -> float:
    """omega_w = v_w tan(delta) / l_v: the bicycle with the chair axle as rear axle."""
    return speed_mps * math.tan(steer_rad) / l_v_m


def nearest_path_point(
    front_xy: FloatArray, waypoints_g: FloatArray, lane_yaw_rad: FloatArray
) -> tuple[float, float]:
    """(e, psi_path): signed cross-track (left positive) and lane direction nearest the point.

    With a single waypoint the lane is the line through it along its direction.
    """
    pts = np.asarray(waypoints_g, dtype=np.float64)
    point = np.asarray(front_xy, dtype=np.float64)
    if len(pts) == 1:
        yaw = float(lane_yaw_rad[0])
        rel = point - pts[0]
        return math.cos(yaw) * float(rel[1]) - math.sin(yaw) * float(rel[0]), yaw
    dist, _, segment_yaw = project_onto_polyline(pts, point)
    return dist, segment_yaw
