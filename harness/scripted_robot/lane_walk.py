"""Walking an order edge's lane points: arc length along them and the pose at a distance.

The scripted fake robot (``harness.scripted_robot``) has no lane follower: it
moves along the lane centre points the dispatcher sends with each edge
(``OrderEdge.trajectory``), so its pose, progress and telemetry are on the lane.
With the cumulative arc length s_0 = 0, s_k = s_(k-1) + |p_k - p_(k-1)|, the
pose at s lies on the segment k with s_k <= s <= s_(k+1):

    p(s) = p_k + t (p_(k+1) - p_k),   t = (s - s_k) / (s_(k+1) - s_k),
    yaw(s) = atan2(y_(k+1) - y_k, x_(k+1) - x_k).

An edge sent without geometry is walked in place over its stated ``distance_m``,
so progress and battery use still follow the order.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass

from protocol.agent_link import OrderEdge, Pose

XY = tuple[float, float]


@dataclass(frozen=True)
class LanePath:
    """An edge's lane points in G and the arc length at each, s_m[0] = 0."""

    points: tuple[XY, ...]
    s_m: tuple[float, ...]

    @property
    def length_m(self) -> float:
        return self.s_m[-1]

    def pose_at(self, s_m: float) -> Pose:
        """The pose ``s_m`` along the path (clamped to its ends), heading along its segment."""
        i = max(0, min(len(self.points) - 2, bisect.bisect_left(self.s_m, s_m) - 1))
        (x0, y0), (x1, y1) = self.points[i], self.points[i + 1]
        seg = self.s_m[i + 1] - self.s_m[i]
        t = 0.0 if seg <= 0 else min(1.0, (s_m - self.s_m[i]) / seg)
        return Pose(
            x_m=x0 + t * (x1 - x0), y_m=y0 + t * (y1 - y0), yaw_rad=math.atan2(y1 - y0, x1 - x0)
        )

    def points_ahead(self, s_m: float, *, count: int, spacing_m: float) -> list[XY]:
        """Up to ``count`` points every ``spacing_m`` beyond ``s_m``, none past the end."""
        ahead = [s_m + spacing_m * (k + 1) for k in range(count)]
        return [(p.x_m, p.y_m) for p in (self.pose_at(s) for s in ahead if s <= self.length_m)]


def lane_path(edge: OrderEdge) -> LanePath:
    """The path the fake robot walks along ``edge``."""
    points = list(edge.trajectory) or [(0.0, 0.0), (0.0, 0.0)]
    if len(points) == 1:
        points.append(points[0])
    s_m = [0.0]
    for a, b in itertools.pairwise(points):
        s_m.append(s_m[-1] + math.dist(a, b))
    if s_m[-1] == 0.0:  # no geometry sent: walk the stated length in place
        s_m[-1] = edge.distance_m
    return LanePath(tuple(points), tuple(s_m))
