"""Corners and junctions: the virtual arc and the image freeze (paper Sec. 3.1.2, Fig. (b), (c)).

At a 90 degree turn of the followed tape (or a same-colour junction where the
route turns) waypoints taken straight off the image would demand a sudden
rotation. Instead the two straight pieces are fitted as lines meeting at the
vertex V with unit directions d_in, d_out and turn angle theta, and replaced
near V by the arc of radius r_arc tangent to both:

    t = r_arc tan(|theta| / 2)          (tangent length)
    T1 = V - t d_in,   T2 = V + t d_out  (tangent points)
    c = T1 + r_arc n,  n = d_in rotated 90 degrees toward the turn

Waypoints run entry segment -> arc -> exit segment at spacing r. Once an arc
exists the image updates freeze (``CornerLatch``) until a straight lane with no
intersection is seen again.

Taped corners are square, and the exit is what the camera measures worst: the
latch freezes on the first frame that shows the corner, where the exit is a
stub of two trace points at the far edge of the view. Points there are good to
about sigma = 2.5 cm across the tape, so an exit seen over a length L fixes its
angle only to about atan(2 sigma / L): 32 degrees for one 8 cm step, 17 for
two. A turn within that (and never less than ``snap_right_angle_rad``) of 90
degrees is taken as square; its exit fixes the vertex's offset, not the angle:

    tolerance = max(snap_right_angle_rad, atan(2 sigma / L_exit))

A one-step stub may lie up to about 25 degrees off square; frozen as measured, an exit
16 degrees off leaves the tape 18 cm beside it after 0.7 m, and the lane is lost.
"""

from __future__ import annotations

import itertools
import math
import statistics
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, wrap_angle
from robot_agent.vision.waypoints import circle_waypoints


@dataclass(frozen=True, slots=True)
class CornerSettings:
    r_arc_m: float = 0.5
    min_turn_rad: float = math.radians(40.0)  # a bend this sharp is a corner, not a curve
    turn_step_rad: float = math.radians(15.0)  # a trace step turning this much is part of a bend
    max_bend_length_m: float = 0.26  # a bend spread over more than this is a curve
    exit_extension_m: float = 0.4  # waypoints continue this far past T2 (or the visible exit)
    snap_right_angle_rad: float = math.radians(12.0)  # turns this close to 90 deg are square
    exit_point_sigma_m: float = 0.025  # [m] across-tape error of a far exit trace point
    arc_step_m: float = 0.005  # dense sampling of the virtual path before circle intersection


@dataclass(frozen=True, slots=True)
class Arc:
    """A circular arc from ``start`` to ``end`` about ``centre`` (all C1 or all G metres)."""

    centre: FloatArray
    radius_m: float
    start: FloatArray
    end: FloatArray
    turn_rad: float  # signed, positive = left (counter-clockwise)

    def points(self, step_m: float) -> FloatArray:
        """Samples from start to end at most ``step_m`` apart along the arc."""
        a0 = math.atan2(self.start[1] - self.centre[1], self.start[0] - self.centre[0])
        n = max(2, math.ceil(abs(self.turn_rad) * self.radius_m / step_m) + 1)
        a = a0 + np.linspace(0.0, self.turn_rad, n)
        return self.centre + self.radius_m * np.column_stack([np.cos(a), np.sin(a)])


@dataclass(frozen=True, slots=True)
class Corner:
    """A detected corner in C1: fitted lines, vertex, virtual arc and its waypoints."""

    vertex: FloatArray
    entry_dir: FloatArray  # unit
    exit_dir: FloatArray  # unit
    turn_rad: float
    arc: Arc
    waypoints: FloatArray  # (N, 2) entry -> arc -> exit, spacing r
    entry_points: FloatArray  # traced points used for the entry fit
    exit_points: FloatArray  # traced points used for the exit fit


def fit_line(points: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """Least-squares line (centroid, unit direction first->last point, max residual m).

    The direction is the principal axis of the points' scatter matrix
    [[sxx, sxy], [sxy, syy]], at angle theta = atan2(2 sxy, sxx - syy) / 2 (what an
    SVD of the centred points gives, in plain floats: a trace has a dozen points).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2).tolist()
    n = len(pts)
    cx, cy = sum(p[0] for p in pts) / n, sum(p[1] for p in pts) / n
    centred = [(x - cx, y - cy) for x, y in pts]
    sxx = sum(x * x for x, _ in centred)
    syy = sum(y * y for _, y in centred)
    sxy = sum(x * y for x, y in centred)
    theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    ux, uy = math.cos(theta), math.sin(theta)
    if (pts[-1][0] - pts[0][0]) * ux + (pts[-1][1] - pts[0][1]) * uy < 0:
        ux, uy = -ux, -uy
    residual = max(abs(y * ux - x * uy) for x, y in centred)  # |(p - c) . (-uy, ux)|
    return np.array([cx, cy]), np.array([ux, uy]), residual


def intersect_lines(p1: FloatArray, d1: FloatArray, p2: FloatArray, d2: FloatArray) -> FloatArray:
    """The point p1 + a d1 = p2 + b d2 (lines must not be parallel)."""
    m = np.column_stack([d1, -d2])
    if abs(float(np.linalg.det(m))) < 1e-9:
        raise ValueError("lines are parallel")
    a, _ = np.linalg.solve(m, p2 - p1)
    return p1 + a * d1


def fillet_arc(vertex: FloatArray, d_in: FloatArray, d_out: FloatArray, r_arc_m: float) -> Arc:
    """The arc of radius ``r_arc_m`` tangent to the entry and exit lines through ``vertex``."""
    turn = wrap_angle(math.atan2(d_out[1], d_out[0]) - math.atan2(d_in[1], d_in[0]))
    if abs(turn) < 1e-9 or abs(abs(turn) - math.pi) < 1e-9:
        raise ValueError(f"no fillet for a turn of {math.degrees(turn):.1f} degrees")
    t = r_arc_m * math.tan(abs(turn) / 2.0)
    start = vertex - t * d_in
    end = vertex + t * d_out
    side = 1.0 if turn > 0 else -1.0
    centre = start + side * r_arc_m * np.array([-d_in[1], d_in[0]])
    return Arc(centre, r_arc_m, start, end, turn)


def _bends(headings: list[float], step_rad: float) -> list[tuple[int, int]]:
    """(first, last) indices of consecutive heading changes of at least ``step_rad``."""
    dh = [b - a for a, b in itertools.pairwise(headings)]
    turning = [abs(d) >= step_rad for d in dh]
    out: list[tuple[int, int]] = []
    k = 0
    while k < len(dh):
        if turning[k]:
            j = k
            # a turning step is never 0: the same sign is the same side of 0
            while j + 1 < len(dh) and turning[j + 1] and (dh[j + 1] > 0) == (dh[k] > 0):
                j += 1
            out.append((k, j))
            k = j + 1
        else:
            k += 1
    return out


def _unwrap(angles: list[float]) -> list[float]:
    """``np.unwrap``: each step taken modulo 2 pi into [-pi, pi) (pi for a step of
    +pi), corrections only for steps of at least pi."""
    out = angles[:1]
    correction = 0.0
    for a, b in itertools.pairwise(angles):
        d = b - a
        if abs(d) >= math.pi:
            wrapped = (d + math.pi) % math.tau - math.pi
            if wrapped == -math.pi and d > 0:
                wrapped = math.pi
            correction += wrapped - d
        out.append(b + correction)
    return out


def find_bend(points: FloatArray, settings: CornerSettings) -> tuple[int, int] | None:
    """Point indices (last entry point, first exit point) of the first sharp bend.

    Plain floats: this runs on every frame's dozen trace points.
    """
    if len(points) < 4:
        return None
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2).tolist()
    seg = [(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(pts)]
    headings = _unwrap([math.atan2(dy, dx) for dx, dy in seg])
    step_m = statistics.median(math.hypot(dx, dy) for dx, dy in seg)
    for a, b in _bends(headings, settings.turn_step_rad):
        total = headings[b + 1] - headings[a]
        if abs(total) >= settings.min_turn_rad and (b - a + 1) * step_m <= (
            settings.max_bend_length_m
        ):
            # heading change dh[k] happens at point k + 1
            entry_end = a if a >= 1 else a + 1
            exit_start = b + 1
            if entry_end >= 1 and len(pts) - exit_start >= 2:
                return entry_end, exit_start
    return None


def detect_corner(points_c1: FloatArray, r_m: float, settings: CornerSettings) -> Corner | None:
    """A corner of the traced centreline with its virtual arc and waypoints, or None."""
    pts = np.asarray(points_c1, dtype=np.float64).reshape(-1, 2)
    bend = find_bend(pts, settings)
    if bend is None:
        return None
    entry, exit_ = pts[: bend[0] + 1], pts[bend[1] :]
    p_in, d_in, _ = fit_line(entry)
    p_out, d_out, _ = fit_line(exit_)
    turn = wrap_angle(math.atan2(d_out[1], d_out[0]) - math.atan2(d_in[1], d_in[0]))
    if abs(turn) < settings.min_turn_rad or abs(turn) > math.radians(150.0):
        return None
    if abs(abs(turn) - math.pi / 2) <= snap_tolerance_rad(exit_, settings):
        # taped corners are square; the short exit piece fixes its offset, not its angle
        side = 1.0 if turn > 0 else -1.0
        d_out = side * np.array([-d_in[1], d_in[0]])
        p_out = exit_.mean(axis=0)
        turn = side * math.pi / 2
    vertex = intersect_lines(p_in, d_in, p_out, d_out)
    arc = fillet_arc(vertex, d_in, d_out, settings.r_arc_m)
    path = corner_path(pts[0], arc, d_in, d_out, exit_[-1], settings)
    waypoints = circle_waypoints(path, r_m)
    return Corner(vertex, d_in, d_out, turn, arc, waypoints, entry, exit_)


def snap_tolerance_rad(exit_points: FloatArray, settings: CornerSettings) -> float:
    """How far from 90 degrees a turn is still square: max(snap, atan(2 sigma / L_exit))."""
    length = float(np.hypot(*(exit_points[-1] - exit_points[0])))
    measured = math.atan2(2.0 * settings.exit_point_sigma_m, max(length, 1e-9))
    return max(settings.snap_right_angle_rad, measured)


def corner_path(
    start: FloatArray,
    arc: Arc,
    d_in: FloatArray,
    d_out: FloatArray,
    last_seen: FloatArray,
    settings: CornerSettings,
) -> FloatArray:
    """Dense path: entry line from ``start`` -> T1 -> arc -> T2 -> exit line.

    Arc samples behind ``start`` (the corner seen late, T1 already passed) are
    dropped; the exit runs past the farther of T2 and the last seen exit point.
    """
    step = settings.arc_step_m
    along = float((arc.start - start) @ d_in)
    arc_pts = arc.points(step)
    pieces: list[FloatArray] = []
    if along > step:
        n = math.ceil(along / step)
        pieces.append(start + np.outer(np.linspace(0.0, along, n + 1)[:-1], d_in))
    else:
        arc_pts = arc_pts[(arc_pts - start) @ d_in >= 0.0]
    pieces.append(arc_pts)
    seen = max(0.0, float((last_seen - arc.end) @ d_out))
    length = seen + settings.exit_extension_m
    n = max(1, math.ceil(length / step))
    pieces.append(arc.end + np.outer(np.linspace(0.0, length, n + 1)[1:], d_out))
    return np.vstack(pieces)


def is_straight(points: FloatArray, *, tolerance_m: float, min_length_m: float) -> bool:
    """A traced lane that is one straight piece: long enough and within ``tolerance_m``."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return False
    (x0, y0), (x1, y1) = pts[0].tolist(), pts[-1].tolist()
    if math.hypot(x1 - x0, y1 - y0) < min_length_m:
        return False
    return fit_line(pts)[2] <= tolerance_m
