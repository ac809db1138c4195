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

Point = tuple[float, float]


def _exit_parameter(a: Point, b: Point, centre: Point, r: float) -> float | None:
    """Largest t in [0, 1] with |a + t (b - a) - centre| = r, the segment leaving the circle.

    Solves |d|^2 t^2 + 2 (f.d) t + |f|^2 - r^2 = 0 with d = b - a, f = a - centre.
    """
    dx, dy = b[0] - a[0], b[1] - a[1]
    fx, fy = a[0] - centre[0], a[1] - centre[1]
    qa = dx * dx + dy * dy
    if qa < 1e-18:
        return None
    qb = 2.0 * (fx * dx + fy * dy)
    qc = fx * fx + fy * fy - r * r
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
    Plain floats: a frame's centreline has a dozen points and ten waypoints, where
    each numpy call would cost more than the arithmetic it does.
    """
    if r_m <= 0:
        raise ValueError(f"waypoint spacing r_m must be positive, got {r_m}")
    line: list[Point] = [
        (x, y) for x, y in np.asarray(centreline, dtype=np.float64).reshape(-1, 2).tolist()
    ]
    if not line:
        return np.zeros((0, 2))
    out = [line[0]]
    seg = 0  # the current waypoint lies on segment seg (from line[seg])
    limit = math.inf if max_points is None else max_points
    while len(out) < limit and seg < len(line) - 1:
        p = out[-1]
        # the first vertex ahead that lies outside the circle bounds the crossing segment
        j = seg + 1
        while j < len(line) and math.hypot(line[j][0] - p[0], line[j][1] - p[1]) < r_m:
            j += 1
        if j == len(line):
            break
        start = p if j - 1 == seg else line[j - 1]  # line[j - 1] inside or on the circle
        t = _exit_parameter(start, line[j], p, r_m)
        if t is None:
            break
        out.append((start[0] + t * (line[j][0] - start[0]), start[1] + t * (line[j][1] - start[1])))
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
