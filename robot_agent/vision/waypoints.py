"""Waypoints by circle intersection (paper Sec. 3.1.2, Fig. waypoint extraction (a)).

p_1 is the first centreline point (the lowest contour row's centre). A circle
of radius r around p_i meets the centreline ahead; the first crossing along
the line is p_{i+1}. Every chord |p_{i+1} - p_i| is exactly r, on straight and
curved lanes alike, and N follows from the visible length and r.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray


def _exit_parameter(a: FloatArray, b: FloatArray, centre: FloatArray, r: float) -> float | None:
    """Largest t in [0, 1] with |a + t (b - a) - centre| = r, the segment leaving the circle.

    Solves |d|^2 t^2 + 2 (f.d) t + |f|^2 - r^2 = 0 with d = b - a, f = a - centre.
    """
    d = b - a
    f = a - centre
    qa = float(d @ d)
    if qa < 1e-18:
        return None
    qb = 2.0 * float(f @ d)
    qc = float(f @ f) - r * r
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return None
    t = (-qb + math.sqrt(disc)) / (2.0 * qa)
    return t if -1e-12 <= t <= 1.0 + 1e-12 else None


def circle_waypoints(
    centreline: FloatArray, r_m: float, *, max_points: int | None = None
) -> FloatArray:
    """Points along ``centreline`` (M, 2), spaced exactly ``r_m`` apart (chord length).

    Starts at ``centreline[0]``; stops when the circle no longer meets the line
    ahead or after ``max_points`` points (the paper's N; None: as many as fit).
    """
    if r_m <= 0:
        raise ValueError(f"waypoint spacing r_m must be positive, got {r_m}")
    line = np.asarray(centreline, dtype=np.float64).reshape(-1, 2)
    if len(line) == 0:
        return np.zeros((0, 2))
    out = [line[0]]
    seg = 0  # the current waypoint lies on segment seg (from line[seg])
    while (max_points is None or len(out) < max_points) and seg < len(line) - 1:
        p = out[-1]
        # the first vertex ahead that lies outside the circle bounds the crossing segment
        dist = np.hypot(*(line[seg + 1 :] - p).T)
        outside = np.flatnonzero(dist >= r_m)
        if len(outside) == 0:
            break
        j = seg + 1 + int(outside[0])  # line[j] is outside, line[j - 1] inside or on
        start = p if j - 1 == seg else line[j - 1]
        t = _exit_parameter(start, line[j], p, r_m)
        if t is None:
            break
        out.append(start + t * (line[j] - start))
        seg = j - 1
    return np.array(out)


def resample_polyline(points: FloatArray, step_m: float) -> FloatArray:
    """Points every ``step_m`` of arc length (last point kept): dense input for curves."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return pts
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    targets = np.arange(0.0, s[-1], step_m)
    if s[-1] - targets[-1] > 1e-9:
        targets = np.append(targets, s[-1])
    return np.column_stack([np.interp(targets, s, pts[:, 0]), np.interp(targets, s, pts[:, 1])])
