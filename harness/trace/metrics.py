"""Tracking figures from per-step ground truth.

Cross-track statistics leave out the stretch around each sharp (untaped-arc)
corner: there the agent's virtual arc of radius r_arc departs from the taped
corner by design, by r_arc (1 / cos(theta / 2) - 1) at a turn of theta (0.21 m
at 90 degrees for r_arc = 0.5 m, 0.04 m at 45, 0.81 m at 135). The zone spans
``r_arc tan(theta / 2) + CORNER_MARGIN_M`` of lane length either side of the
vertex (the arc's tangent points lie r_arc tan(theta / 2) from it: r_arc at 90
degrees, 1.21 r_arc at 135; the margin covers the settling after the arc).
``corner_max_offset_m`` reports the largest error inside those zones.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from protocol.geometry import FloatArray
from protocol.hospital_map import Lane

CORNER_MARGIN_M = 0.30  # [m] beyond r_arc either side of a corner vertex
# a vertex turning more than this, without an arc: the vision's corner threshold
# (VisionSettings.corner_min_turn_deg) with a margin below it
SHARP_TURN_RAD = math.radians(35.0)


def corner_zones(lane: Lane, r_arc_m: float) -> list[tuple[float, float]]:
    """Arc-length intervals (s0, s1) around each sharp corner of the lane's path."""
    pts = np.array([[v.x, v.y] for v in lane.path])
    seg = np.diff(pts, axis=0)
    zones = []
    for i in range(1, len(pts) - 1):
        if lane.path[i].arc_radius_m is not None:
            continue
        a, b = seg[i - 1], seg[i]
        turn = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        if abs(turn) < SHARP_TURN_RAD:
            continue
        half = r_arc_m * math.tan(abs(turn) / 2.0) + CORNER_MARGIN_M
        # measured on the centreline: arcs elsewhere on the path shorten it
        s = _centreline_s(lane.centreline, pts[i])
        zones.append((s - half, s + half))
    return zones


def _centreline_s(centreline: FloatArray, point: FloatArray) -> float:
    d = np.linalg.norm(centreline - point, axis=1)
    i = int(np.argmin(d))
    return float(np.linalg.norm(np.diff(centreline[: i + 1], axis=0), axis=1).sum())


@dataclass(frozen=True)
class TraceMetrics:
    completed: bool
    cross_track_rms_m: float
    cross_track_max_m: float
    corner_max_offset_m: float
    lane_losses: int
    coupling_faults: int
    max_lateral_accel_mps2: float
    max_longitudinal_accel_mps2: float
    max_jerk_mps3: float
    max_slip_mps: float
    stop_error_m: float
    distance_m: float
    sim_time_s: float
    wall_time_s: float
    frames_processed: int
    outcome: str
    failed_at_m: float | None = None  # along the course from the start, where it failed
    failure_reason: str | None = None  # why, in words (None: completed)

    def as_dict(self) -> dict[str, float | int | bool | str]:
        return {k: (round(v, 5) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def split_by_zones(
    s_m: FloatArray, error_m: FloatArray, zones: list[tuple[float, float]]
) -> tuple[FloatArray, FloatArray]:
    """(errors outside every corner zone, errors inside one)."""
    inside = np.zeros(len(s_m), dtype=bool)
    for s0, s1 in zones:
        inside |= (s_m >= s0) & (s_m <= s1)
    return error_m[~inside], error_m[inside]


def rms(values: FloatArray) -> float:
    return float(np.sqrt(np.mean(values**2))) if len(values) else 0.0


def max_abs(values: FloatArray) -> float:
    return float(np.max(np.abs(values))) if len(values) else 0.0
