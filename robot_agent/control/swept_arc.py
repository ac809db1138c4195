"""The arc the protective field's corridor bends along: the one that carries the robot
along the path it follows, not the yaw rate it commands this tick.

On a straight lane the commanded curvature omega / v swings by +-0.1 to 0.16 1/m as
the tracker corrects a centimetre here and there (towing, the robot also yaws as the
chair's articulation settles); bent by 0.16 1/m the 2.5 m corridor ends 0.3 m to one
side, so something stepping onto the tape from that side is seen late, or the field
looks past it. The path the robot follows is steadier and is where it will drive: the
circle tangent to the robot's heading at its centre (R's origin) that best fits the
path from ``from_m`` to ``to_m`` ahead of the robot's foot on it. Every point p_i on
that circle of curvature kappa satisfies

    kappa |p_i|^2 = 2 y_i,

so the least-squares fit over the path sampled every ``step_m`` is

    kappa = sum(2 y_i |p_i|^2) / sum(|p_i|^4),

which weighs the far points most: they decide where the corridor lies. A robot yawed
or beside the path bends its corridor back onto the path.
"""

from __future__ import annotations

import numpy as np

from protocol.geometry import FloatArray, PolylineProjector, Pose2D, polyline_length

MIN_PATH_AHEAD_M = 0.3  # [m] less path than this ahead of the robot: no fit


def path_arc_curvature(
    path_g: FloatArray,
    robot_g: Pose2D,
    *,
    from_m: float,
    to_m: float,
    step_m: float = 0.05,
    max_offset_m: float = 0.3,
) -> float | None:
    """The curvature [1/m] (positive: left) of the arc through R's origin along the
    robot's heading that best fits ``path_g`` (N x 2 in G, travel order) between
    ``from_m`` and ``to_m`` along it past the robot's foot. None when the robot is more
    than ``max_offset_m`` off the path or less than ``MIN_PATH_AHEAD_M`` of it lies
    ahead: then the path says nothing about where the robot drives."""
    pts = np.asarray(path_g, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return None
    offset, s_robot, _ = PolylineProjector(pts).project(np.array([robot_g.x_m, robot_g.y_m]))
    length = polyline_length(pts)
    end = min(s_robot + to_m, length)
    start = s_robot + from_m
    if abs(offset) > max_offset_m or end - start < MIN_PATH_AHEAD_M:
        return None
    ahead_r = robot_g.inverse().apply(_resample(pts, np.arange(start, end + 1e-9, step_m)))
    d2 = (ahead_r * ahead_r).sum(axis=1)
    return float((2.0 * ahead_r[:, 1] * d2).sum() / (d2 * d2).sum())


def _resample(points: FloatArray, s_m: FloatArray) -> FloatArray:
    """The polyline's points at arc lengths ``s_m`` (linear between its vertices)."""
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(chords)])
    return np.column_stack([np.interp(s_m, s, points[:, 0]), np.interp(s_m, s, points[:, 1])])
