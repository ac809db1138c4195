"""Rule ``straight-approach``: stations without the straight tape docking needs.

A station's yaw is the towing direction. Docking at a pickup aligns at the
pre-dock pose ahead of the station, backs onto the chair and tows off ahead; a
destination is reached towing, so the chair trails behind the station. The tape
must therefore run straight for ``straight_approach_m`` (1.5 m) on the docking
side: ahead of a pickup, behind a destination, on either side of a charger or
the depot (a robot arrives at those alone, from whichever side it likes).

Straight means every centreline point from the station's foot on the lane to
that length lies within ``straight_tolerance_m`` of the line through the foot
along the lane's heading there; a lane that ends sooner is short. A short
stretch is reported up to where its bend begins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.geometry import project_onto_polyline
from protocol.hospital_map import LANE_SAMPLE_STEP_M, HospitalMap, Station
from routing.contacts import arc_lengths
from routing.map_check.problems import CheckLimits, Problem, Where

Side = Literal["ahead", "behind"]
SIDES: dict[str, tuple[Side, ...]] = {
    "pickup": ("ahead",),
    "destination": ("behind",),
    "charger": ("ahead", "behind"),
    "depot": ("ahead", "behind"),
}
WHY: dict[str, str] = {
    "pickup": "ahead of it, where it aligns to dock and tows away",
    "destination": "behind it, where it is towed in",
    "charger": "on either side",
    "depot": "on either side",
}


@dataclass(frozen=True, slots=True)
class Straight:
    """The straight tape on one side of a station: its length and what ends it."""

    length_m: float
    ends_at: tuple[float, float]
    bends: bool  # True: a corner or curve ends it; False: the lane's end


def straight_run(
    station: Station, points: np.ndarray, side: Side, limit_m: float, tol_m: float
) -> Straight:
    """The straight tape from the station's foot along ``side``, up to ``limit_m``."""
    xy = np.array([station.pose.x, station.pose.y])
    _, s0, heading = project_onto_polyline(points, xy)
    along = math.cos(station.pose.yaw_rad - heading) >= 0  # the yaw runs with the lane's s
    sign = 1.0 if along == (side == "ahead") else -1.0
    s = arc_lengths(points)
    ahead = sign * (s - s0)
    window = (ahead >= 0) & (ahead <= limit_m + LANE_SAMPLE_STEP_M)
    order = np.argsort(ahead[window])
    pts, dist = points[window][order], ahead[window][order]
    foot = np.array([np.interp(s0, s, points[:, 0]), np.interp(s0, s, points[:, 1])])
    normal = np.array([-math.sin(heading), math.cos(heading)])
    offset = np.abs((pts - foot) @ normal)
    off = offset > tol_m
    if not off.any():
        return Straight(float(dist[-1]), (float(pts[-1, 0]), float(pts[-1, 1])), False)
    # the bend begins at the last sample still on the line (within a tenth of the
    # tolerance) before the first one off it
    k = int(np.argmax(off))
    on_line = np.nonzero(offset[:k] <= tol_m / 10)[0]
    j = int(on_line[-1]) if len(on_line) else 0
    return Straight(float(dist[j]), (float(pts[j, 0]), float(pts[j, 1])), True)


def approach_problems(hospital: HospitalMap, limits: CheckLimits) -> list[Problem]:
    out = []
    need = limits.straight_approach_m - LANE_SAMPLE_STEP_M  # one sample of slack
    for st in hospital.stations:
        points = hospital.lane(st.lane).centreline
        runs = [
            straight_run(st, points, side, limits.straight_approach_m, limits.straight_tolerance_m)
            for side in SIDES[st.kind]
        ]
        best = max(runs, key=lambda r: r.length_m)
        if best.length_m >= need:
            continue
        what = "a bend" if best.bends else "the lane's end"
        message = (
            f"{st.kind} {st.name!r} has {best.length_m:.2f} m of straight tape on lane "
            f"{st.lane!r} {WHY[st.kind]}, up to {what} at "
            f"({best.ends_at[0]:.2f}, {best.ends_at[1]:.2f}); docking needs "
            f"{limits.straight_approach_m:.2f} m"
        )
        where = Where(station=st.name, lanes=(st.lane,), point=(st.pose.x, st.pose.y))
        out.append(Problem("straight-approach", "error", where, message))
    return out
