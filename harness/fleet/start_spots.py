"""Where a simulated fleet's robots wake up when there are more robots than homes.

Spots along the lanes ``SPACING_M`` apart and 1.5 m clear of every station, facing
along the tape: on a shared floor two robots must not start in one footprint, and a
robot parked on a station's approach would block its docking.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap

SPACING_M = 3.0  # [m] robots start this far apart along the lanes
STATION_CLEARANCE_M = 1.5  # [m] no spot this close to a station


class NoRoomError(ValueError):
    """The map has fewer free spots than robots; the message says how many it has."""


def start_poses(hospital: HospitalMap, count: int, *, taken: Sequence[Pose2D] = ()) -> list[Pose2D]:
    """``count`` spots along the lanes, ``SPACING_M`` apart, clear of stations and of ``taken``."""
    stations = np.array([[s.pose.x, s.pose.y] for s in hospital.stations]).reshape(-1, 2)
    spots: list[Pose2D] = []
    occupied = list(taken)
    for lane in hospital.lanes:
        pts = lane.centreline
        step = max(1, round(SPACING_M / 0.01))
        for i in range(step // 2, len(pts) - 1, step):
            p, q = pts[i], pts[min(i + 5, len(pts) - 1)]
            if len(stations) and np.min(np.linalg.norm(stations - p, axis=1)) < STATION_CLEARANCE_M:
                continue
            if any(abs(p[0] - s.x_m) + abs(p[1] - s.y_m) < 1.0 for s in occupied):
                continue
            spot = Pose2D(float(p[0]), float(p[1]), float(np.arctan2(*(q - p)[::-1])))
            spots.append(spot)
            occupied.append(spot)
    if len(spots) < count:
        raise NoRoomError(f"the map has room for {len(spots)} robots along its lanes, not {count}")
    return spots[:count]
