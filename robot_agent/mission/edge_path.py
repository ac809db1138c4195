"""An order edge's lane as a polyline in G: progress along it and points at a distance.

The dispatcher sends each edge's lane centre points (``OrderEdge.trajectory``,
start to end, about every 0.25 m); the agent measures how far its reference point
(the robot centre, or the chair's axle when towing) has come by projecting it
onto that polyline, and places stop points on it.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.agent_link import OrderEdge, OrderNode
from protocol.geometry import FloatArray

RECENT_POINTS = 4  # projections remembered per path


class EdgePath:
    """The lane points of one edge in travel order, with their arc lengths."""

    def __init__(self, points: FloatArray) -> None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(pts) < 2:
            raise ValueError(f"an edge path needs at least two points, got {len(pts)}")
        self.points = pts
        self.s_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        # the segments' terms of the projection, computed once: the mission asks for
        # progress several times a control tick, for the same reference point
        ab = np.diff(pts, axis=0)
        self._ax, self._ay = pts[:-1, 0].copy(), pts[:-1, 1].copy()
        self._abx, self._aby = ab[:, 0].copy(), ab[:, 1].copy()
        self._len2 = np.maximum(self._abx**2 + self._aby**2, 1e-18)
        self._seg_m = np.sqrt(self._len2)
        # the last few points projected, (x, y) -> (signed d, s): a tick asks about the
        # reference point and the (fixed) stop point in turn
        self._recent: dict[tuple[float, float], tuple[float, float]] = {}

    @classmethod
    def of(cls, edge: OrderEdge, start: OrderNode, end: OrderNode) -> EdgePath:
        if len(edge.trajectory) >= 2:
            return cls(np.array(edge.trajectory, dtype=np.float64))
        a, b = start.position, end.position
        return cls(np.array([[a.x_m, a.y_m], [b.x_m, b.y_m]]))

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    def progress_m(self, xy: tuple[float, float]) -> float:
        """Arc length of the foot of ``xy`` on the path (0 at the start)."""
        return self._project(xy)[1]

    def cross_track_m(self, xy: tuple[float, float]) -> float:
        """Signed distance of ``xy`` from the path (left of travel > 0)."""
        return self._project(xy)[0]

    def _project(self, xy: tuple[float, float]) -> tuple[float, float]:
        """(signed distance, arc length) of the closest point, as
        ``protocol.geometry.project_onto_polyline``: t_i = clip((p - a_i).ab_i / |ab_i|^2)."""
        x, y = float(xy[0]), float(xy[1])
        known = self._recent.get((x, y))
        if known is not None:
            return known
        # np.minimum/np.maximum: np.clip's own overhead is larger than this whole sum
        t = np.minimum(
            np.maximum(((x - self._ax) * self._abx + (y - self._ay) * self._aby) / self._len2, 0.0),
            1.0,
        )
        fx, fy = self._ax + t * self._abx, self._ay + t * self._aby
        i = int(np.argmin((x - fx) ** 2 + (y - fy) ** 2))
        s = float(self._seg_m[:i].sum() + t[i] * self._seg_m[i])
        rx, ry = x - float(fx[i]), y - float(fy[i])
        d = math.hypot(rx, ry)
        signed = d if self._abx[i] * ry - self._aby[i] * rx >= 0 else -d
        if len(self._recent) >= RECENT_POINTS:
            del self._recent[next(iter(self._recent))]  # the oldest entry
        self._recent[(x, y)] = (signed, s)
        return signed, s

    def point_at(self, s_m: float) -> tuple[float, float]:
        s = min(max(s_m, 0.0), self.length_m)
        return (
            float(np.interp(s, self.s_m, self.points[:, 0])),
            float(np.interp(s, self.s_m, self.points[:, 1])),
        )

    def heading_at(self, s_m: float) -> float:
        found = int(np.searchsorted(self.s_m, s_m, side="right")) - 1
        i = min(max(found, 0), len(self.points) - 2)
        d = self.points[i + 1] - self.points[i]
        return math.atan2(float(d[1]), float(d[0]))


def lane_beyond(
    centreline: FloatArray, end_s_m: float, direction: int, extra_m: float
) -> FloatArray:
    """The lane's points past arc length ``end_s_m`` in the travel direction, up to ``extra_m``."""
    pts = np.asarray(centreline, dtype=np.float64)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    if direction > 0:
        keep = (s > end_s_m + 1e-6) & (s <= end_s_m + extra_m)
        return pts[keep]
    keep = (s < end_s_m - 1e-6) & (s >= end_s_m - extra_m)
    return pts[keep][::-1]


def joined(path: EdgePath, more: FloatArray) -> EdgePath:
    """``path`` continued by the points ``more``."""
    if len(more) == 0:
        return path
    return EdgePath(np.vstack([path.points, more]))
