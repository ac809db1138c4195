"""Pure pursuit (Coulter 1992) on the same waypoints, the baseline the paper argues against.

The goal point g is where the circle of radius L_d around the reference point
(the wheelchair axle, which is the rear axle of the towing bicycle, or the robot
centre standalone) leaves the waypoint polyline ahead. With alpha the angle of g
seen from the reference heading, the arc through the reference point tangent to
its heading and through g has curvature

    kappa = 2 sin(alpha) / L_d,   omega = v kappa.

When the whole remaining polyline lies inside the circle the last waypoint is the
goal, at its actual distance.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray, Pose2D


def lookahead_point(
    reference_xy: FloatArray, waypoints_g: FloatArray, start_index: int, lookahead_m: float
) -> FloatArray:
    """The first point, walking the polyline from ``start_index``, at ``lookahead_m``.

    The walk starts at the segment ending at waypoint ``start_index`` (or at it, for
    index 0) and returns where the first segment leaving the circle crosses it. If no
    segment does, the reference is either far from the path (aim at the first
    waypoint outside the circle) or near its end (aim at the last waypoint).
    """
    pts = np.asarray(waypoints_g, dtype=np.float64)
    centre = np.asarray(reference_xy, dtype=np.float64)
    first = max(start_index - 1, 0)
    for a, b in zip(pts[first:-1], pts[first + 1 :], strict=True):
        hit = _circle_exit(a - centre, b - centre, lookahead_m)
        if hit is not None:
            return centre + hit
    outside = np.flatnonzero(np.linalg.norm(pts[first:] - centre, axis=1) >= lookahead_m)
    return pts[first + int(outside[0])].copy() if len(outside) else pts[-1].copy()


def pursuit_curvature(reference_pose: Pose2D, goal_xy: FloatArray) -> float:
    """kappa = 2 sin(alpha) / L with L the actual distance to the goal point."""
    goal_r = reference_pose.inverse().apply(np.asarray(goal_xy, dtype=np.float64))[0]
    distance_m = float(np.hypot(goal_r[0], goal_r[1]))
    if distance_m < 1e-9:
        return 0.0
    alpha = math.atan2(float(goal_r[1]), float(goal_r[0]))
    return 2.0 * math.sin(alpha) / distance_m


def _circle_exit(a: FloatArray, b: FloatArray, radius_m: float) -> FloatArray | None:
    """Point of segment a->b (relative to the circle centre) where it exits the circle."""
    ab = b - a
    qa = float(ab @ ab)
    if qa < 1e-18:
        return None
    qb = 2.0 * float(a @ ab)
    qc = float(a @ a) - radius_m * radius_m
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return None
    t = (-qb + math.sqrt(disc)) / (2.0 * qa)  # the larger root: leaving the circle
    if 0.0 <= t <= 1.0:
        return a + t * ab
    return None
