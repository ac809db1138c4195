"""The straight tape the current image shows, carried to now by the wheels' odometry.

Towing, the path at the chair axle exists only in earlier frames: each was put
into G with a pose reading, and every reading carries the pose sensor's white
read-out noise (2 mm, 2 mrad; 2 mrad is 3 mm at the 1.5 m between the axle and
the view) on top of its drift. A law that holds the axle on that path steers
that noise. On a straight tape nothing of the path is needed beyond what the
camera sees now: the line through the tape in C1, put into the robot frame R by
the camera's mount and into the chair frame W by the hitch, gives the axle's
cross-track e and heading error e_psi with no pose reading at all. The only
motion that enters is the robot's since the frame's stamp (the perception
latency, under 0.1 s), taken from the wheels' odometry: short enough for an
encoder's slip not to matter, and free of the pose sensor's read-out noise.

For the line L through point p with direction phi, in W (axle at the origin):

    e     = sin(phi) p_x - cos(phi) p_y     (the axle's signed distance, left positive)
    e_psi = wrap(-phi)                      (the chair's heading against the tape)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from robot_agent.pose_history import PoseHistory


@dataclass(frozen=True, slots=True)
class SeenLine:
    """A straight tape in some frame: a point on it and its direction (travel order)."""

    x_m: float
    y_m: float
    yaw_rad: float

    def seen_from(self, a_T_b: Pose2D) -> SeenLine:
        """The line given in B, expressed in A."""
        p = a_T_b.apply(np.array([[self.x_m, self.y_m]]))[0]
        return SeenLine(float(p[0]), float(p[1]), wrap_angle(self.yaw_rad + a_T_b.yaw_rad))


def fit_line(points: FloatArray) -> SeenLine:
    """The least-squares line through ``points`` (N x 2, N >= 2), directed from the
    first point toward the last, given by the first point's foot on it."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        raise ValueError(f"a line needs at least two points, got {len(pts)}")
    centre = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
    direction = vt[0]
    if float((pts[-1] - pts[0]) @ direction) < 0.0:
        direction = -direction
    near = centre + float((pts[0] - centre) @ direction) * direction  # foot of the first
    return SeenLine(float(near[0]), float(near[1]), math.atan2(direction[1], direction[0]))


def axle_errors(line_r: SeenLine, r_T_w: Pose2D) -> tuple[float, float]:
    """(e, e_psi) of the chair axle (the W origin) against a line given in R."""
    line = line_r.seen_from(r_T_w.inverse())
    phi = line.yaw_rad
    e = math.sin(phi) * line.x_m - math.cos(phi) * line.y_m
    return e, wrap_angle(-phi)


class StraightTapeView:
    """The straight tape of the newest frame, in the odometry frame O, and the wheels'
    odometry, so it can be given in the robot frame of now."""

    def __init__(self, r_T_c1: Pose2D, *, span_s: float = 1.0) -> None:
        self._r_T_c1 = r_T_c1
        self._odometry = PoseHistory(span_s)
        self._pose = Pose2D()  # odometry frame O: where the wheels say R is
        self._seen: SeenLine | None = None  # the newest frame's straight tape, in O

    def advance(self, t_s: float, twist_r: FloatArray, dt_s: float) -> None:
        """Integrate one step of the body twist (vx, vy, wz) measured by the wheels."""
        vx, vy, wz = (float(v) for v in np.asarray(twist_r).reshape(3))
        self._pose = self._pose.compose(Pose2D(vx * dt_s, vy * dt_s, wz * dt_s))
        self._odometry.add(t_s, self._pose)

    def observe(self, stamp_s: float, centreline_c1: FloatArray | None) -> None:
        """A frame's straight tape (C1 metres, travel order), or None: it showed none."""
        if centreline_c1 is None or len(centreline_c1) < 2:
            self._seen = None
            return
        try:
            o_T_r = self._odometry.at(stamp_s)  # where R was when the frame was taken
        except LookupError:
            o_T_r = self._pose
        self._seen = fit_line(centreline_c1).seen_from(o_T_r.compose(self._r_T_c1))

    def clear(self) -> None:
        self._seen = None

    def line_now(self) -> SeenLine | None:
        """The newest frame's straight tape, in R now; None if it showed none."""
        if self._seen is None:
            return None
        return self._seen.seen_from(self._pose.inverse())
