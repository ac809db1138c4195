"""A map prior of the lane shape, registered to what the camera saw.

Towing, the camera sees the floor 0.48-1.41 m ahead of the robot centre and only
0.31 m either side at its near edge, so on a 1.25 m arc the tape leaves the view
for most of the turn. The robot carries the hospital map, whose lane centreline
(``Lane.centreline``, metres in G) gives the shape of the lane beyond the view.
The agent's G is the drifting pose sensor's, so the map lane is first
*registered* to the seen waypoints: a rigid transform ``agent_T_map`` fitted by
point-to-line ICP,

    min over (dx, dy, dphi)   sum_i rho( n_i . (q_i' - f_i) ) + lambda |(dx, dy, dphi)|^2
                              + N (sigma_r / sigma_psi)^2 psi'^2,
    q_i' = R(dphi) (q_i - c) + c + (dx, dy),   q_i = agent_T_map^-1 p_i,

p_i the seen waypoints (agent G), f_i and n_i the nearest prior sample and its
normal, c the centroid of the q_i, rho the Huber loss, psi' the fitted yaw of
agent_T_map (its prior: the pose sensor's yaw drift, sigma_psi = 0.01 rad, weighed
against sigma_r = 3 mm per point). The damping lambda keeps
what the points do not constrain (the shift along a straight lane) at the last
estimate, so the registration carries over from frame to frame and picks up the
along-lane shift as soon as a curve is in view. A fit whose r.m.s. residual
exceeds a gate is rejected (the camera followed something else, or the map is
wrong) and the prior is not used.

Vision stays primary: the prior only *continues* the seen path beyond its last
point (``continue_along_prior``). Without a corner radius it stops short of a
sharp taped corner, where the vision's own virtual arc takes over (paper Sec.
3.1.2). Given the virtual arc's radius r_arc (``corner_radius_m``), it continues
through the corner along the same arc built on the map's vertex instead
(``fillet_sharp_corners``): tangent to both legs, tangent length
r_arc tan(|theta| / 2). At 120-135 degrees the camera sees the exit leg only as
a stub at the edge of the view, which fixes the exit's angle to tens of degrees
(vision/corners.py); the map knows it exactly.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import FloatArray, Pose2D

IndexArray = NDArray[np.intp]

PRIOR_STEP_M = 0.02  # [m] the prior is resampled to this spacing (sagitta on R 1.25 m: 0.04 mm)
SHARP_TURN_RAD = math.radians(20.0)  # a vertex turning more than this is a taped corner
HUBER_M = 0.01  # [m] residuals beyond this count linearly (a glimpse at the view's edge)
DAMPING = 1e-3  # lambda, relative to the number of points (m^2 per point)
# the agent's G turns away from the map's only as far as the pose sensor's yaw drifts
# (0.002 rad per sqrt(m), a few milliradians between fiducials): a fit turning the
# prior further is traded against the seen points as if each were this far off
YAW_PRIOR_RAD = 0.02  # [rad] one standard deviation of agent_T_map's yaw
YAW_PRIOR_POINT_M = 0.0015  # [m] ... against this residual per seen point


@dataclass(frozen=True, slots=True)
class PriorRegistration:
    """One fit of the map lane to the seen waypoints."""

    agent_T_map: Pose2D  # maps map points into the agent's (drifting) G
    residual_rms_m: float  # of the seen points to the registered prior
    offset_m: float  # the farthest the fit moves a seen point from the map's own frame
    points: int
    accepted: bool


class PriorPolyline:
    """The followed lane's centreline resampled to ``PRIOR_STEP_M``, with its tangents
    and the arc lengths of its sharp (taped, unrounded) corners."""

    def __init__(self, centreline_g: FloatArray) -> None:
        pts = np.asarray(centreline_g, dtype=np.float64).reshape(-1, 2)
        if len(pts) < 2:
            raise ValueError(f"lane_prior_g needs at least two points, got {len(pts)}")
        chords = np.diff(pts, axis=0)
        lengths = np.linalg.norm(chords, axis=1)
        keep = np.concatenate([[True], lengths > 1e-9])
        pts = pts[keep]
        chords = np.diff(pts, axis=0)
        lengths = np.linalg.norm(chords, axis=1)
        s = np.concatenate([[0.0], np.cumsum(lengths)])
        turn = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(chords[:, 1], chords[:, 0])))))
        self.sharp_s_m = s[1:-1][turn > SHARP_TURN_RAD]
        self.length_m = float(s[-1])
        n = max(2, math.ceil(self.length_m / PRIOR_STEP_M) + 1)
        self.s_m = np.linspace(0.0, self.length_m, n)
        self.points = np.column_stack(
            [np.interp(self.s_m, s, pts[:, 0]), np.interp(self.s_m, s, pts[:, 1])]
        )
        d = np.gradient(self.points, axis=0)
        self.heading_rad = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        # left normal of each sample, and the coordinates as contiguous rows for ``nearest``
        self.normals = np.column_stack([-np.sin(self.heading_rad), np.cos(self.heading_rad)])
        self._xs, self._ys = self.points[:, 0].copy(), self.points[:, 1].copy()

    def reversed(self) -> PriorPolyline:
        return PriorPolyline(self.points[::-1])

    def nearest(self, points: FloatArray, window: slice | None = None) -> IndexArray:
        """Index of the nearest sample to each point, searched within ``window``."""
        q = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        lo = 0 if window is None else window.indices(len(self.points))[0]
        part = window or slice(None)
        # one (N, W) array per axis, not an (N, W, 2) temporary; same sums as over the pair
        dx = q[:, 0:1] - self._xs[part]
        dy = q[:, 1:2] - self._ys[part]
        dx *= dx
        dy *= dy
        dx += dy
        return lo + np.argmin(dx, axis=1)


def _max_half_turn_tan(prior: PriorPolyline) -> float:
    """max tan(|theta| / 2) over the prior's sharp corners (0 without any)."""
    if len(prior.sharp_s_m) == 0:
        return 0.0
    before = np.interp(prior.sharp_s_m - 2 * PRIOR_STEP_M, prior.s_m, prior.heading_rad)
    after = np.interp(prior.sharp_s_m + 2 * PRIOR_STEP_M, prior.s_m, prior.heading_rad)
    return float(np.max(np.tan(np.abs(np.angle(np.exp(1j * (after - before)))) / 2.0)))


def has_tight_arc(points: FloatArray, radius_m: float, *, window_m: float = 0.16) -> bool:
    """Whether the polyline holds an arc tighter than ``radius_m``: three successive
    ``window_m`` stretches each turning more than window / radius, the same way (a
    sharp corner's turn falls into at most two of them)."""
    prior = PriorPolyline(points)
    step = max(1, round(window_m / PRIOR_STEP_M))
    turns = np.diff(prior.heading_rad[::step])
    tight = np.abs(turns) > (step * PRIOR_STEP_M) / radius_m
    same = np.sign(turns)
    for i in range(len(turns) - 2):
        if tight[i : i + 3].all() and abs(same[i : i + 3].sum()) == 3:
            return True
    return False


def fillet_sharp_corners(
    points: FloatArray, radius_m: float, *, min_turn_rad: float = SHARP_TURN_RAD
) -> FloatArray:
    """The polyline with each vertex turning more than ``min_turn_rad`` rounded by the
    arc of ``radius_m`` tangent to its legs (vision/corners.py's virtual arc on the
    map's vertex); the samples within the tangent length of the vertex are replaced.

    A tangent length r tan(|theta| / 2) longer than 0.45 of the way to the next
    corner or end is cut to it (a smaller radius), so that roundings never overlap.
    """
    pts = _distinct(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    if len(pts) < 3:
        return pts
    chords = np.diff(pts, axis=0)
    lengths = np.linalg.norm(chords, axis=1)
    dirs = chords / lengths[:, None]
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    turns = np.angle(np.exp(1j * np.diff(np.arctan2(dirs[:, 1], dirs[:, 0]))))
    sharp = [k for k in range(1, len(pts) - 1) if abs(turns[k - 1]) > min_turn_rad]
    if not sharp:
        return pts
    marks = [0.0, *(float(s[k]) for k in sharp), float(s[-1])]
    keep = np.ones(len(pts), dtype=bool)
    arcs: dict[int, FloatArray] = {}
    for j, k in enumerate(sharp, start=1):
        theta = float(turns[k - 1])
        half = math.tan(abs(theta) / 2.0)
        room = 0.45 * min(marks[j] - marks[j - 1], marks[j + 1] - marks[j])
        t = min(radius_m * half, room)
        keep &= np.abs(s - s[k]) >= t
        arcs[k] = _fillet(pts[k], dirs[k - 1], dirs[k], theta, t / half)
    out: list[FloatArray] = []
    for k in range(len(pts)):
        if k in arcs:
            out.append(arcs[k])
        elif keep[k]:
            out.append(pts[k : k + 1])
    return np.vstack(out)


def _fillet(
    vertex: FloatArray, d_in: FloatArray, d_out: FloatArray, theta: float, radius_m: float
) -> FloatArray:
    """Samples T1 -> T2 of the arc tangent to the lines in and out of ``vertex``."""
    t1 = vertex - radius_m * math.tan(abs(theta) / 2.0) * d_in
    side = 1.0 if theta > 0 else -1.0
    centre = t1 + side * radius_m * np.array([-d_in[1], d_in[0]])
    a0 = math.atan2(t1[1] - centre[1], t1[0] - centre[0])
    n = max(2, math.ceil(abs(theta) * radius_m / PRIOR_STEP_M) + 1)
    a = a0 + np.linspace(0.0, theta, n)
    return centre + radius_m * np.column_stack([np.cos(a), np.sin(a)])


def _distinct(pts: FloatArray) -> FloatArray:
    """The points without repeats (a zero-length chord has no direction)."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    return pts[keep]


def register_prior(
    prior: PriorPolyline,
    seen_g: FloatArray,
    *,
    initial: Pose2D,
    max_residual_m: float,
    max_offset_m: float = 0.3,
    window: slice | None = None,
    iterations: int = 6,
) -> PriorRegistration:
    """Point-to-line ICP of the prior onto the seen waypoints (module docstring).

    Accepted when the r.m.s. point-to-line residual is within ``max_residual_m`` and
    the fit puts no seen point more than ``max_offset_m`` from where the map itself
    (the identity) would: that bounds the pose drift the prior may absorb (about
    1 cm per sqrt(m) driven, reset by the fiducials), so a prior slid along the lane
    to fit a tape the map does not have is refused.
    """
    p = np.asarray(seen_g, dtype=np.float64).reshape(-1, 2)
    transform = initial
    damping = DAMPING * len(p) * np.eye(3)
    for _ in range(iterations):
        q = transform.inverse().apply(p)
        idx = prior.nearest(q, window)
        normal = prior.normals[idx]
        r = np.sum((q - prior.points[idx]) * normal, axis=1)
        c = q.mean(axis=0)
        rel = q - c
        # d r_i / d(dx, dy, dphi): the normal, and the normal . J (q_i - c), J = 90 deg
        jac = np.column_stack([normal, normal[:, 0] * -rel[:, 1] + normal[:, 1] * rel[:, 0]])
        w = np.minimum(1.0, HUBER_M / np.maximum(np.abs(r), 1e-12))
        weighted_t = (jac * w[:, None]).T
        h = weighted_t @ jac + damping
        rhs = -weighted_t @ r
        # the yaw prior: (psi_T - dphi) / sigma, psi_T the transform's yaw (the update
        # below turns it by -dphi); without it a glimpse of an arc at the view's edge
        # turned the prior by 0.08 rad, 8 cm at a metre (arc-100cm, seed 0)
        yaw_weight = len(p) * (YAW_PRIOR_POINT_M / YAW_PRIOR_RAD) ** 2
        h[2, 2] += yaw_weight
        rhs[2] += yaw_weight * transform.yaw_rad
        dx, dy, dphi = np.linalg.solve(h, rhs)
        co, si = math.cos(dphi), math.sin(dphi)
        # q' = R(dphi)(q - c) + c + d  ==  correction.apply(q)
        correction = Pose2D(
            c[0] - (co * c[0] - si * c[1]) + dx, c[1] - (si * c[0] + co * c[1]) + dy, dphi
        )
        transform = transform.compose(correction.inverse())
        if math.hypot(dx, dy) < 1e-5 and abs(dphi) < 1e-5:
            break
    q = transform.inverse().apply(p)
    idx = prior.nearest(q, window)
    normal = prior.normals[idx]
    residual = float(np.sqrt(np.mean(np.sum((q - prior.points[idx]) * normal, axis=1) ** 2)))
    offset = float(np.max(np.linalg.norm(q - p, axis=1)))
    accepted = residual <= max_residual_m and offset <= max_offset_m
    return PriorRegistration(transform, residual, offset, len(p), accepted)


def orient_prior(prior: PriorPolyline, seen_g: FloatArray) -> PriorPolyline:
    """The prior in the direction of travel: reversed when the seen waypoints
    (ordered from the near edge of the view outward) run against it."""
    p = np.asarray(seen_g, dtype=np.float64).reshape(-1, 2)
    idx = prior.nearest(p[[0, -1]])
    return prior if idx[1] >= idx[0] else prior.reversed()


def continue_along_prior(
    points_g: FloatArray,
    lane_yaw_rad: FloatArray,
    prior: PriorPolyline,
    agent_T_map: Pose2D,
    *,
    extend_m: float,
    spacing_m: float,
    window: slice | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The path, then the registered prior beyond its last point, ``extend_m`` long.

    The continuation starts at the foot of the path's last point on the prior and
    stops at the prior's end or ``spacing_m`` short of its next sharp corner (the
    vision builds the virtual arc there), so a lane that ends still ends.
    """
    pts = np.asarray(points_g, dtype=np.float64).reshape(-1, 2)
    yaws = np.asarray(lane_yaw_rad, dtype=np.float64).reshape(-1)
    if len(pts) == 0 or extend_m <= 0.0:
        return pts, yaws
    end_map = agent_T_map.inverse().apply(pts[-1:])
    s0 = float(prior.s_m[int(prior.nearest(end_map, window)[0])])
    s_stop = min(prior.length_m, s0 + extend_m)
    ahead = prior.sharp_s_m[prior.sharp_s_m > s0 + 1e-9]
    if len(ahead):
        s_stop = min(s_stop, float(ahead[0]) - spacing_m)
    s = s0 + spacing_m * np.arange(1, int(max(s_stop - s0, 0.0) / spacing_m) + 1)
    if len(s) == 0:
        return pts, yaws
    xy = np.column_stack(
        [np.interp(s, prior.s_m, prior.points[:, 0]), np.interp(s, prior.s_m, prior.points[:, 1])]
    )
    heading = np.interp(s, prior.s_m, prior.heading_rad) + agent_T_map.yaw_rad
    return np.vstack([pts, agent_T_map.apply(xy)]), np.concatenate([yaws, heading])


class LanePrior:
    """The registration state of one followed lane's map prior across frames.

    ``observe`` takes each frame's seen waypoints (agent G, near edge first) and
    re-fits ``agent_T_map`` on the seen centreline's last ``fit_length_m``, starting
    from the last accepted fit; ``extend`` continues a path along the prior while
    the latest fit is accepted. With ``corner_radius_m`` the continuation runs
    through sharp corners on their virtual arc (``fillet_sharp_corners``), and
    ``through_corner`` gives a corner's whole path from the map.
    """

    def __init__(
        self,
        centreline_g: FloatArray,
        *,
        fit_length_m: float,
        max_residual_m: float,
        max_offset_m: float,
        extend_m: float,
        fit_frames: int = 10,
        window_m: tuple[float, float] = (2.0, 4.0),
        corner_radius_m: float | None = None,
    ) -> None:
        self._prior = PriorPolyline(centreline_g)
        # the path continued along: the tape, or the tape with its corners rounded
        self._path = (
            None
            if corner_radius_m is None
            else PriorPolyline(fillet_sharp_corners(self._prior.points, corner_radius_m))
        )
        # the longest tangent length of the roundings (r_arc tan(|theta| / 2))
        self._corner_reach = (
            0.0 if corner_radius_m is None else corner_radius_m * _max_half_turn_tan(self._prior)
        )
        self._oriented = False
        self._fit_length_m = fit_length_m
        self._max_residual_m = max_residual_m
        self._max_offset_m = max_offset_m
        self._extend_m = extend_m
        self._seen: deque[FloatArray] = deque(maxlen=fit_frames)
        self._transform = Pose2D()
        self._window_m = window_m
        self._centre: int | None = None  # prior index near the newest seen point
        self.registration: PriorRegistration | None = None
        self.rejected_fits = 0

    def observe(self, seen_g: FloatArray) -> PriorRegistration:
        """Register the prior to the recent seen waypoints, this frame's included."""
        pts = np.asarray(seen_g, dtype=np.float64).reshape(-1, 2)
        if len(pts) < 2:
            raise ValueError(f"a seen lane needs at least two waypoints, got {len(pts)}")
        if not self._oriented:
            oriented = orient_prior(self._prior, pts)
            if oriented is not self._prior and self._path is not None:
                self._path = self._path.reversed()
            self._prior = oriented
            self._oriented = True
        self._seen.append(pts)
        recent = np.vstack(list(self._seen))
        recent = recent[np.linalg.norm(recent - pts[-1], axis=1) <= self._fit_length_m]
        fit = register_prior(
            self._prior,
            recent,
            initial=self._transform,
            max_residual_m=self._max_residual_m,
            max_offset_m=self._max_offset_m,
            window=self._window(),
        )
        self.registration = fit
        if fit.accepted:
            self._transform = fit.agent_T_map
            end = fit.agent_T_map.inverse().apply(pts[-1:])
            self._centre = int(self._prior.nearest(end, self._window())[0])
        else:
            self.rejected_fits += 1
        return fit

    def extend(
        self, points_g: FloatArray, lane_yaw_rad: FloatArray, *, spacing_m: float
    ) -> tuple[FloatArray, FloatArray] | None:
        """The path continued along the prior; None while the latest fit is rejected."""
        if not self.accepted:
            return None
        if self._path is not None:
            return continue_along_prior(
                points_g,
                lane_yaw_rad,
                self._path,
                self._transform,
                extend_m=self._extend_m,
                spacing_m=spacing_m,
                window=self._path_window(),
            )
        return continue_along_prior(
            points_g,
            lane_yaw_rad,
            self._prior,
            self._transform,
            extend_m=self._extend_m,
            spacing_m=spacing_m,
            window=self._window(),
        )

    def near_corner(self, reference_g: FloatArray, *, margin_m: float) -> bool:
        """Whether the point (agent G) is within a taped corner's rounding, its
        tangent length r_arc tan(|theta| / 2) either side of the vertex, plus
        ``margin_m``. False without a corner radius or an accepted fit."""
        if self._path is None or not self.accepted or len(self._prior.sharp_s_m) == 0:
            return False
        q = self._transform.inverse().apply(np.asarray(reference_g, dtype=np.float64).reshape(1, 2))
        s = float(self._prior.s_m[int(self._prior.nearest(q, self._window())[0])])
        return bool(np.any(np.abs(self._prior.sharp_s_m - s) <= self._corner_reach + margin_m))

    @property
    def accepted(self) -> bool:
        """Whether the latest registration is accepted (the prior may be used)."""
        return self.registration is not None and self.registration.accepted

    def through_corner(
        self, start_g: FloatArray, *, spacing_m: float, length_m: float
    ) -> tuple[FloatArray, FloatArray] | None:
        """The path from ``start_g`` (agent G) ``length_m`` along the rounded prior: a
        corner's virtual arc built on the map's vertex instead of the image's. None
        without a corner radius or an accepted fit."""
        if self._path is None or not self.accepted:
            return None
        start = np.asarray(start_g, dtype=np.float64).reshape(1, 2)
        path = continue_along_prior(
            start,
            np.zeros(1),
            self._path,
            self._transform,
            extend_m=length_m,
            spacing_m=spacing_m,
            window=self._path_window(),
        )
        return path

    def _path_window(self) -> slice | None:
        """``_window`` on the rounded path: the same arc lengths, widened by what the
        roundings shorten the lane (each arc is shorter than its two tangents)."""
        if self._centre is None or self._path is None:
            return None
        slack = self._prior.length_m - self._path.length_m
        s_c = float(self._prior.s_m[self._centre])
        behind, ahead = self._window_m
        lo = np.searchsorted(self._path.s_m, s_c - behind - slack)
        hi = np.searchsorted(self._path.s_m, s_c + ahead)
        return slice(int(lo), int(hi) + 1)

    def _window(self) -> slice | None:
        """Prior samples from 2 m behind to 4 m ahead of the newest seen point: keeps the
        search cheap and a lane passing near itself from matching its other part."""
        if self._centre is None:
            return None
        behind, ahead = (int(m / PRIOR_STEP_M) for m in self._window_m)
        return slice(max(0, self._centre - behind), self._centre + ahead + 1)
