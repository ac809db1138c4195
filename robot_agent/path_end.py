"""Where the followed path must end: a transfer, where the route leaves the tape.

Seen waypoints beyond the end are dropped, and a corner seen at the end is not
rounded by a virtual arc: the robot must stop on the vertex, where the lane it
pivots onto leaves (``LaneFollower.path_end``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, Pose2D
from robot_agent.control.waypoint_memory import before_end
from robot_agent.vision.pipeline import LaneObservation
from robot_agent.vision.waypoints import circle_waypoints

END_CORNER_M = 0.4  # [m] a corner seen this close to the path end is the end's corner
END_FRAME_MARGIN_M = 0.05  # [m] a frame starting this close to the path end adds nothing
MIN_SPACING_M = 0.02  # [m] the entry line's waypoints are at least this far apart


@dataclass(frozen=True, slots=True)
class PathEnd:
    """The followed path ends at this point of the tape (the follower's frame), reached
    travelling along ``yaw_rad``: a transfer where the route leaves the tape, which may
    turn a corner here or go on. Seen waypoints beyond it are dropped, and a corner
    seen at it is not rounded by a virtual arc (the robot must stop on the vertex)."""

    x_m: float
    y_m: float
    yaw_rad: float


def end_corner_waypoints(
    obs: LaneObservation, g_T_c1: Pose2D, end: PathEnd | None
) -> FloatArray | None:
    """A corner seen at the path end: the entry line up to its vertex (G), no arc;
    None when there is no path end or no corner at it."""
    corner = obs.corner
    if end is None or corner is None:
        return None
    vertex = g_T_c1.apply(corner.vertex.reshape(1, 2))[0]
    if math.hypot(vertex[0] - end.x_m, vertex[1] - end.y_m) > END_CORNER_M:
        return None
    entry = np.vstack([corner.entry_points, corner.vertex.reshape(1, 2)])
    spacing = float(np.median(np.linalg.norm(np.diff(obs.waypoints_c1, axis=0), axis=1)))
    points = circle_waypoints(entry, max(spacing, MIN_SPACING_M))
    if len(points) and float(np.linalg.norm(points[-1] - corner.vertex)) > 0.01:
        points = np.vstack([points, corner.vertex.reshape(1, 2)])
    return g_T_c1.apply(points)


def points_before_end(
    points_g: FloatArray, end: PathEnd | None, *, frame_start: bool = False
) -> FloatArray | None:
    """The points before the path end (all without one); None when a frame's first
    point is already at the end (the view has passed it: nothing to add)."""
    if end is None or len(points_g) == 0:
        return points_g
    xy = np.array([end.x_m, end.y_m])
    if frame_start and before_end(points_g[:1], xy, end.yaw_rad, margin_m=END_FRAME_MARGIN_M) == 0:
        return None
    return points_g[: before_end(points_g, xy, end.yaw_rad)]
