"""Planar geometry shared by every process: SE(2) poses and lane centrelines.

Frames follow DESIGN.md: x, y on the floor, z up, yaw counter-clockwise from +x,
metres and radians everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A pose in SE(2): the frame B seen from frame A is ``A_T_B``.

    ``a_T_b.compose(b_T_c) == a_T_c``; ``apply`` maps points given in B into A.
    """

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0

    def compose(self, other: Pose2D) -> Pose2D:
        """``self * other`` as homogeneous matrices (paper Eq. 3 chains these)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return Pose2D(
            self.x_m + c * other.x_m - s * other.y_m,
            self.y_m + s * other.x_m + c * other.y_m,
            wrap_angle(self.yaw_rad + other.yaw_rad),
        )

    def inverse(self) -> Pose2D:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return Pose2D(
            -(c * self.x_m + s * self.y_m),
            -(-s * self.x_m + c * self.y_m),
            wrap_angle(-self.yaw_rad),
        )

    def apply(self, points: FloatArray) -> FloatArray:
        """Map an (N, 2) array of points from the child frame into the parent frame."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        rot = np.array([[c, -s], [s, c]])
        return pts @ rot.T + np.array([self.x_m, self.y_m])

    def matrix(self) -> FloatArray:
        """The 3x3 homogeneous matrix (paper Eq. 4)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([[c, -s, self.x_m], [s, c, self.y_m], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, m: FloatArray) -> Pose2D:
        return cls(float(m[0, 2]), float(m[1, 2]), math.atan2(float(m[1, 0]), float(m[0, 0])))

    def distance_to(self, other: Pose2D) -> float:
        return math.hypot(self.x_m - other.x_m, self.y_m - other.y_m)


def fillet_polyline(vertices: FloatArray, radii_m: list[float | None], step_m: float) -> FloatArray:
    """Sample a polyline whose interior vertices may be rounded by tangent arcs.

    Vertex i (not the first or last) with radius r is replaced by the arc of radius r
    tangent to both adjacent segments; the tangent points lie at r * tan(theta / 2)
    from the vertex, theta being the turn angle. Returns an (N, 2) array of points
    spaced at most ``step_m`` apart along the curve, first and last vertex included.
    """
    pts = np.asarray(vertices, dtype=np.float64)
    out: list[FloatArray] = [pts[:1]]
    cursor = pts[0]
    for i in range(1, len(pts)):
        vertex = pts[i]
        radius = radii_m[i] if 0 < i < len(pts) - 1 else None
        if radius:
            arc = _fillet_arc(pts[i - 1], vertex, pts[i + 1], radius, step_m)
            out.append(_sample_segment(cursor, arc[0], step_m))
            out.append(arc[1:])
            cursor = arc[-1]
        else:
            out.append(_sample_segment(cursor, vertex, step_m))
            cursor = vertex
    return np.vstack(out)


def fillet_tangent_length(
    prev: FloatArray, vertex: FloatArray, nxt: FloatArray, radius_m: float
) -> float:
    """Distance from the vertex to each tangent point of a fillet of ``radius_m``."""
    d_in = _unit(vertex - prev)
    d_out = _unit(nxt - vertex)
    turn = math.atan2(d_in[0] * d_out[1] - d_in[1] * d_out[0], float(d_in @ d_out))
    return radius_m * math.tan(abs(turn) / 2.0)


def _unit(v: FloatArray) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _sample_segment(a: FloatArray, b: FloatArray, step_m: float) -> FloatArray:
    """Points after ``a`` up to and including ``b``."""
    length = float(np.linalg.norm(b - a))
    n = max(1, math.ceil(length / step_m))
    t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
    return a + t * (b - a)


def _fillet_arc(
    prev: FloatArray, vertex: FloatArray, nxt: FloatArray, radius_m: float, step_m: float
) -> FloatArray:
    d_in = _unit(vertex - prev)
    d_out = _unit(nxt - vertex)
    turn = math.atan2(d_in[0] * d_out[1] - d_in[1] * d_out[0], float(d_in @ d_out))
    if abs(turn) < 1e-9:
        return np.vstack([vertex, vertex])
    tangent_len = radius_m * math.tan(abs(turn) / 2.0)
    start = vertex - d_in * tangent_len
    side = 1.0 if turn > 0 else -1.0  # left turn: centre on the left of the entry direction
    normal = np.array([-d_in[1], d_in[0]]) * side
    centre = start + normal * radius_m
    a0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
    n = max(2, math.ceil(abs(turn) * radius_m / step_m) + 1)
    angles = a0 + np.linspace(0.0, turn, n)
    return centre + radius_m * np.column_stack([np.cos(angles), np.sin(angles)])


def polyline_length(points: FloatArray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def project_onto_polyline(points: FloatArray, point: FloatArray) -> tuple[float, float, float]:
    """Closest point of a polyline to ``point``.

    Returns (signed distance, arc length s at the foot, lane heading there); the
    distance is positive when the point lies to the left of the travel direction.
    """
    return PolylineProjector(points).project(point)


class PolylineProjector:
    """``project_onto_polyline`` for one polyline and many points: the segments' terms
    a_i, ab_i = b_i - a_i, |ab_i|^2 and |ab_i| are computed once.

    Foot on segment i: t_i = clip((p - a_i).ab_i / |ab_i|^2, 0, 1), f_i = a_i + t_i ab_i;
    the closest foot wins, s = sum_{k<i} |ab_k| + t_i |ab_i|.
    """

    def __init__(self, points: FloatArray) -> None:
        pts = np.asarray(points, dtype=np.float64)
        self._a = pts[:-1]
        self._ab = pts[1:] - self._a
        self._len2 = np.maximum((self._ab * self._ab).sum(axis=1), 1e-18)
        self._len = np.sqrt(self._len2)

    def project(self, point: FloatArray) -> tuple[float, float, float]:
        """(signed distance, arc length s at the foot, lane heading there)."""
        a, ab = self._a, self._ab
        t = np.minimum(np.maximum(((point - a) * ab).sum(axis=1) / self._len2, 0.0), 1.0)
        foot = a + t[:, None] * ab
        dist2 = ((point - foot) ** 2).sum(axis=1)
        i = int(np.argmin(dist2))
        s = float(self._len[:i].sum() + t[i] * self._len[i])
        heading = math.atan2(ab[i, 1], ab[i, 0])
        rel = point - foot[i]
        cross = ab[i, 0] * rel[1] - ab[i, 1] * rel[0]
        dist = math.sqrt(float(dist2[i]))
        return (dist if cross >= 0 else -dist), s, heading


def near_distances(probes: FloatArray, points: FloatArray, radius_m: float) -> FloatArray:
    """Distance from each probe to its nearest point, exact wherever it is <= ``radius_m``.

    Points are bucketed into square cells of side ``radius_m``: any point within
    ``radius_m`` of a probe lies in the probe's cell or one of its 8 neighbours,
    so only those pairs are measured (probes with none get +inf). Cost is
    proportional to the pairs in those cells, not to len(probes) * len(points).
    """
    cells = np.floor(points / radius_m).astype(np.int64)
    origin = cells.min(axis=0) - 1
    span = cells.max(axis=0) - origin + 2  # cells per axis, with a margin of one
    point_keys = (cells[:, 0] - origin[0]) * span[1] + (cells[:, 1] - origin[1])
    order = np.argsort(point_keys, kind="stable")
    sorted_keys = point_keys[order]
    probe_cells = np.floor(probes / radius_m).astype(np.int64) - origin
    out = np.full(len(probes), np.inf)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            cx, cy = probe_cells[:, 0] + dx, probe_cells[:, 1] + dy
            inside = (cx >= 0) & (cx < span[0]) & (cy >= 0) & (cy < span[1])
            keys = np.where(inside, cx * span[1] + cy, -1)
            lo = np.searchsorted(sorted_keys, keys, side="left")
            counts = np.searchsorted(sorted_keys, keys, side="right") - lo
            total = int(counts.sum())
            if total == 0:
                continue
            probe_idx = np.repeat(np.arange(len(probes)), counts)
            within_cell = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
            point_idx = order[np.repeat(lo, counts) + within_cell]
            d = np.linalg.norm(probes[probe_idx] - points[point_idx], axis=1)
            np.minimum.at(out, probe_idx, d)
    return out
