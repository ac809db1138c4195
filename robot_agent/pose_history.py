"""The last second of pose readings, looked up at a camera frame's stamp.

A frame's waypoints go from C1 to G with the pose AT THE FRAME'S STAMP (paper
Eq. 2-3), not the pose when its observation arrives (``perception.queue``).
"""

from __future__ import annotations

from bisect import bisect_left
from collections import deque

from protocol.geometry import Pose2D, wrap_angle


class PoseHistory:
    """The last ``span_s`` of pose readings, for looking up the pose at a frame's stamp."""

    def __init__(self, span_s: float = 1.0) -> None:
        self._span_s = span_s
        self._stamps: deque[float] = deque()
        self._poses: deque[Pose2D] = deque()

    def add(self, stamp_s: float, pose: Pose2D) -> None:
        if self._stamps and stamp_s <= self._stamps[-1]:
            return  # the same reading again
        self._stamps.append(stamp_s)
        self._poses.append(pose)
        while self._stamps[0] < stamp_s - self._span_s:
            self._stamps.popleft()
            self._poses.popleft()

    def at(self, stamp_s: float) -> Pose2D:
        """Linear interpolation (yaw through the wrapped difference), clamped at the ends."""
        stamps, poses = self._stamps, self._poses
        if not stamps:
            raise LookupError("no pose reading yet")
        i = bisect_left(stamps, stamp_s)  # stamps[i - 1] < stamp_s <= stamps[i]
        if i == 0:
            return poses[0]
        if i == len(stamps):
            return poses[-1]
        t0, t1, p0, p1 = stamps[i - 1], stamps[i], poses[i - 1], poses[i]
        u = (stamp_s - t0) / (t1 - t0)
        return Pose2D(
            p0.x_m + u * (p1.x_m - p0.x_m),
            p0.y_m + u * (p1.y_m - p0.y_m),
            wrap_angle(p0.yaw_rad + u * wrap_angle(p1.yaw_rad - p0.yaw_rad)),
        )
