"""Where a waiting chair stands, from the depth camera's range profile: its caster pair.

Facing the chair, the profile sees its front casters as two short clusters of
returns (the tyre's front face, its forks, and the inner side faces seen at an
angle), the main wheels farther back. The fit, all in the robot frame R:

1. Segment the returns into clusters along the bearing: neighbouring points closer
   than ``JOIN_M`` belong together (one hole may be bridged). A cluster's end is a
   *silhouette* when the bin beyond it sees farther (or nothing): then the cluster
   really ends there, rather than at a hole, the field of view or a nearer object.
2. Hypotheses: pairs of narrow clusters near the expected caster positions whose
   separation matches a candidate model's caster spacing s within ``SPACING_TOL_M``;
   the front-most pair wins (a chair's main wheels stand behind its casters, and a
   compact chair's main-wheel track equals a bariatric chair's caster spacing).
3. The front line: the two tyres' front faces are collinear, perpendicular to W's x.
   Robustly fitted (``cv2.fitLine`` with the Huber loss) to the points within
   ``FRONT_BAND_M`` of each cluster's front along the current normal, twice; the
   normal n, pointing from the chair to the camera, is W's x axis:
   psi_W = atan2(n_y, n_x).
4. Each caster's centre along the line is the middle of its cluster's extent
   projected onto the line's direction t (the side faces project onto the edges); a
   cluster cut short by a hole, the field of view or an occluder is placed s from
   its fully seen partner instead. The axles sit a caster radius r_c behind the
   front line:

       m = (c_left + c_right) / 2 - r_c n                                       (1)

The estimate's error is the sensor's: range noise and the bin width at the
silhouettes (a quarter degree, 3-4 mm at the usual 0.8 m), the mount's
calibration, and whatever of the casters the view cuts off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from protocol.robot import WheelchairModel

JOIN_M = 0.05  # [m] neighbouring returns this close belong to one cluster
SPACING_TOL_M = 0.04  # [m] a pair's separation this close to a model's caster spacing
MAX_CLUSTER_WIDTH_M = 0.16  # [m] wider clusters are not a caster seen from the front
FRONT_BAND_M = 0.012  # [m] points this close to a cluster's front make its front face
MAX_PAIR_YAW_RAD = math.radians(30.0)  # a pair's line this far from facing the robot: no chair
MIN_FRONT_POINTS = 3  # per caster, for the front line


@dataclass(frozen=True, slots=True)
class Cluster:
    """Consecutive returns of one object; ``clean_*``: the end is a silhouette."""

    points: FloatArray  # (K, 2) in R
    clean_start: bool  # the low-bearing end (the robot's right)
    clean_end: bool

    @property
    def clean(self) -> bool:
        return self.clean_start and self.clean_end


@dataclass(frozen=True, slots=True)
class CasterFit:
    """The chair's caster pair in R, as the profile shows it."""

    mid_x_m: float  # caster axle midpoint, Eq. (1)
    mid_y_m: float
    yaw_rad: float  # W's yaw in R (x toward the casters, so about pi facing the robot)
    spacing_m: float  # caster centres apart as measured
    model: WheelchairModel  # the candidate whose spacing the pair matched
    points: int  # returns on the two casters
    residual_m: float  # RMS distance of the front-face points to the front line
    both_seen: bool  # both casters seen edge to edge (else one placed from the other)

    def w_pose(self) -> Pose2D:
        """The chair's W frame in R: the main axle, c behind the caster midpoint."""
        c = self.model.caster_offset_m
        return Pose2D(
            self.mid_x_m - c * math.cos(self.yaw_rad),
            self.mid_y_m - c * math.sin(self.yaw_rad),
            self.yaw_rad,
        )

    def docking_pose(self) -> Pose2D:
        """Where the robot stands when docked to this chair, in R: l_v ahead of W."""
        return self.w_pose().compose(Pose2D(self.model.l_v_m, 0.0, 0.0))


@dataclass(frozen=True, slots=True)
class NoFit:
    """Why no caster pair was found."""

    reason: str


def merge_profiles(ranges: Sequence[FloatArray]) -> FloatArray:
    """Per-bin median of several frames' ranges (inf counts, nan is ignored): holes,
    flying pixels and outliers of single frames drop out, the noise shrinks."""
    stack = np.vstack([np.asarray(r, dtype=np.float64) for r in ranges])
    valid = ~np.isnan(stack)
    out = np.full(stack.shape[1], np.nan)
    some = valid.any(axis=0)
    if some.any():
        out[some] = np.nanmedian(stack[:, some], axis=0)
    return out


def profile_points(bearings_rad: FloatArray, ranges_m: FloatArray, r_T_d: Pose2D) -> FloatArray:
    """(N, 2) points in R of every bin (nan where the bin holds no finite range)."""
    r = np.where(np.isfinite(ranges_m), ranges_m, np.nan)
    local = np.stack([r * np.cos(bearings_rad), r * np.sin(bearings_rad)], axis=1)
    return r_T_d.apply(local)


def segment(ranges_m: FloatArray, points: FloatArray) -> list[Cluster]:
    """Clusters of consecutive returns, step 1 of the module docstring."""
    clusters: list[Cluster] = []
    n = ranges_m.shape[0]
    i = 0
    while i < n:
        if not np.isfinite(ranges_m[i]):
            i += 1
            continue
        members = [i]
        j = i + 1
        while j < n:
            k = j
            if np.isnan(ranges_m[j]) and j + 1 < n and np.isfinite(ranges_m[j + 1]):
                k = j + 1  # bridge one hole
            if (
                not np.isfinite(ranges_m[k])
                or np.hypot(*(points[k] - points[members[-1]])) > JOIN_M
            ):
                break
            members.append(k)
            j = k + 1
        first, last = members[0], members[-1]
        clusters.append(
            Cluster(
                points[members],
                _silhouette(ranges_m, first, first - 1),
                _silhouette(ranges_m, last, last + 1),
            )
        )
        i = last + 1
    return clusters


def _silhouette(ranges_m: FloatArray, inside: int, outside: int) -> bool:
    """The bin beyond a cluster's end sees past it (farther, or nothing in the band)."""
    n = ranges_m.shape[0]
    step = outside - inside
    if 0 <= outside < n and np.isnan(ranges_m[outside]):
        outside += step  # a hole at the end: the bin past it decides, one bin less sharp
    if outside < 0 or outside >= n:
        return False  # the field of view ends there
    beyond = ranges_m[outside]
    return bool(np.isposinf(beyond) or (np.isfinite(beyond) and beyond > ranges_m[inside] + JOIN_M))


def fit_caster_pair(
    bearings_rad: FloatArray,
    ranges_m: FloatArray,
    *,
    r_T_d: Pose2D,
    models: Sequence[WheelchairModel],
    expected_mid_r: tuple[float, float],
    search_radius_m: float,
) -> CasterFit | NoFit:
    """The caster pair nearest the camera among the hypotheses (module docstring)."""
    points = profile_points(bearings_rad, ranges_m, r_T_d)
    origin = np.array([r_T_d.x_m, r_T_d.y_m])
    expected = np.asarray(expected_mid_r, dtype=np.float64)
    reach = search_radius_m + max(m.caster_spacing_m for m in models) / 2.0
    casters = [
        c
        for c in segment(ranges_m, points)
        if len(c.points) >= 2
        and _width(c, origin) <= MAX_CLUSTER_WIDTH_M
        and float(np.min(np.hypot(*(c.points - expected).T))) <= reach
    ]
    best: tuple[float, Cluster, Cluster, WheelchairModel] | None = None
    for a_i, a in enumerate(casters):
        for b in casters[a_i + 1 :]:
            hypothesis = _pair_hypothesis(a, b, origin, models)
            if hypothesis is not None and (best is None or hypothesis[0] < best[0]):
                best = (hypothesis[0], a, b, hypothesis[1])
    if best is None:
        seen = len(casters)
        return NoFit(
            f"no caster pair in view: {seen} caster-sized object{'s' if seen != 1 else ''} "
            f"within {reach:.2f} m of where the casters should be, none a catalog spacing apart"
        )
    _, a, b, model = best
    return _refine(a, b, model, origin)


def _width(cluster: Cluster, origin: FloatArray) -> float:
    """The cluster's extent across the line of sight."""
    centre = cluster.points.mean(axis=0)
    sight = (centre - origin) / max(float(np.linalg.norm(centre - origin)), 1e-9)
    across = cluster.points @ np.array([-sight[1], sight[0]])
    return float(across.max() - across.min())


def _pair_hypothesis(
    a: Cluster, b: Cluster, origin: FloatArray, models: Sequence[WheelchairModel]
) -> tuple[float, WheelchairModel] | None:
    """(mean range of the pair's fronts, the model) if the pair can be a caster pair."""
    front_a, front_b = _nearest(a, origin), _nearest(b, origin)
    mid = (front_a + front_b) / 2.0
    normal = _toward(front_b - front_a, origin - mid)
    direction = np.array([-normal[1], normal[0]])
    separation = abs(_centre(b.points, mid, direction) - _centre(a.points, mid, direction))
    model = min(models, key=lambda m: abs(m.caster_spacing_m - separation))
    if abs(model.caster_spacing_m - separation) > SPACING_TOL_M:
        return None
    sight = (origin - mid) / max(float(np.linalg.norm(origin - mid)), 1e-9)
    if math.acos(max(-1.0, min(1.0, float(normal @ sight)))) > MAX_PAIR_YAW_RAD:
        return None
    return float(np.linalg.norm(mid - origin)), model


def _nearest(cluster: Cluster, origin: FloatArray) -> FloatArray:
    return cluster.points[int(np.argmin(np.hypot(*(cluster.points - origin).T)))]


def _toward(direction: FloatArray, target: FloatArray) -> FloatArray:
    """The unit normal of ``direction`` on the side of ``target``."""
    t = direction / max(float(np.linalg.norm(direction)), 1e-12)
    normal = np.array([-t[1], t[0]])
    return normal if float(normal @ target) >= 0.0 else -normal


def _refine(
    a: Cluster, b: Cluster, model: WheelchairModel, origin: FloatArray
) -> CasterFit | NoFit:
    """Steps 3 and 4: the front line, then the casters' centres along it."""
    front_a, front_b = _nearest(a, origin), _nearest(b, origin)
    mid0 = (front_a + front_b) / 2.0
    normal = _toward(front_b - front_a, origin - mid0)
    point = mid0
    front = np.empty((0, 2))
    for _ in range(2):
        front = np.vstack([_front_face(a, normal), _front_face(b, normal)])
        if len(front) < 2 * MIN_FRONT_POINTS:
            return NoFit(f"too few returns on the casters' front faces ({len(front)})")
        vx, vy, x0, y0 = cv2.fitLine(front.astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01)
        point = np.array([float(x0[0]), float(y0[0])])
        normal = _toward(np.array([float(vx[0]), float(vy[0])]), origin - point)
    direction = np.array([-normal[1], normal[0]])
    residual = float(np.sqrt(np.mean(((front - point) @ normal) ** 2)))
    centre_a = _centre(_front_face(a, normal), point, direction)
    centre_b = _centre(_front_face(b, normal), point, direction)
    spacing = abs(centre_b - centre_a)
    sign = 1.0 if centre_b > centre_a else -1.0
    if a.clean and not b.clean:
        centre_b = centre_a + sign * model.caster_spacing_m
    elif b.clean and not a.clean:
        centre_a = centre_b - sign * model.caster_spacing_m
    along = (centre_a + centre_b) / 2.0
    mid = point + along * direction - model.caster_radius_m * normal
    return CasterFit(
        mid_x_m=float(mid[0]),
        mid_y_m=float(mid[1]),
        yaw_rad=wrap_angle(math.atan2(float(normal[1]), float(normal[0]))),
        spacing_m=spacing,
        model=model,
        points=len(a.points) + len(b.points),
        residual_m=residual,
        both_seen=a.clean and b.clean,
    )


def _front_face(cluster: Cluster, normal: FloatArray) -> FloatArray:
    """The cluster's points within FRONT_BAND_M of its front along ``normal``."""
    depth = cluster.points @ normal
    return cluster.points[depth >= depth.max() - FRONT_BAND_M]


def _centre(points: FloatArray, point: FloatArray, direction: FloatArray) -> float:
    """The middle of the points' extent along the front line (from ``point``)."""
    along = (points - point) @ direction
    return float((along.min() + along.max()) / 2.0)
