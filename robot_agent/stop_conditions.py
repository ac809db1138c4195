"""Where a lane follower stops, and the distance left to it.

The reference point is the chair's axle when towing and the robot centre standalone.
A station is a point on the followed lane (``StopAtPoint``): the distance is measured
along the held path from the reference's foot to the point's. A distance still to
travel (``StopAfterDistance``) runs down with wheel odometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray
from robot_agent.control.waypoint_memory import along_path_distance

STOP_REACH_M = 0.05  # [m] a stop point this far past the seen path is "not seen yet"
STOP_LATERAL_M = 0.3  # [m] and one this far beside it (its foot is on another leg)


@dataclass(frozen=True, slots=True)
class StopAtPoint:
    """Stop when the reference point (chair axle towing, robot centre standalone)
    reaches the foot of this G point on the followed lane (a station)."""

    x_m: float
    y_m: float


@dataclass(frozen=True, slots=True)
class StopAfterDistance:
    """Stop after the reference point has travelled this far (wheel odometry)."""

    distance_m: float


StopCondition = StopAtPoint | StopAfterDistance


def stop_distance_m(
    stop: StopCondition, *, travelled_m: float, path_g: FloatArray, reference_xy: FloatArray
) -> float | None:
    """Distance left to ``stop`` along the held path ``path_g`` (N x 2 in G) from
    ``reference_xy``; None while a stop point is beyond the path seen so far."""
    if isinstance(stop, StopAfterDistance):
        return stop.distance_m - travelled_m
    return along_path_distance(
        path_g,
        reference_xy,
        np.array([stop.x_m, stop.y_m]),
        reach_m=STOP_REACH_M,
        lateral_m=STOP_LATERAL_M,
    )
