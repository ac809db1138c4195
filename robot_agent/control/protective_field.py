"""The protective field: slow down and stop for what the depth camera sees in the way.

Each depth frame (``RangeProfile``, read at ``FieldSettings.rate_hz`` while driving)
becomes points in the robot frame R; the ones inside the swept corridor count.
The corridor follows the arc that carries the robot along the path it follows
(control/swept_arc.py; the commanded kappa = omega / v only without a path ahead; a
straight band when kappa ~ 0), and is as wide as the wider of the robot body and,
towing, the chair's wheels, plus a margin each side. For a point p and the arc's
centre c = (0, 1/kappa) the point is inside when | |p - c| - 1/|kappa| | <= w/2, and
the distance to it along the arc is the angle swept from the robot to it times
1/|kappa|. The clearance is that distance from the robot's front, taken at the
``robust_rank``-th nearest point so a stray outlier never stops a robot.

Only returns that something solid would give count: a bin whose range no neighbour
within ``CLUSTER_BINS`` bins confirms (within ``CLUSTER_TOL_M``, or ``CLUSTER_TOL_REL``
of the range) is the stereo pair's random outlier or a flying pixel, and is dropped
before the corridor test. The thinnest thing the field must see, a 2.5 cm frame tube,
spans over four 0.25 deg bins at 2.5 m; three isolated outliers landing in the
corridor of one frame, which the rank alone let through about once in 250 empty
frames, are left out.

A jerk-limited stop from speed v at deceleration a and jerk j needs

    d(v) = v^2 / (2 a) + v a / (2 j)

(ramp to -a, hold, ramp back: the S-curve of control/speed_profile.py), plus the
distance driven during the depth latency. With clearance c and stand-off s the
robot is asked to stop after c - s at the comfort limits (the lane follower's own
speed plan brakes for it; where that does not fit, because something stepped in,
short of ``min_standoff_m``); when even the comfort stop would end within
``contact_margin_m`` it brakes hard (``emergency_decel_mps2``) and says so. It
resumes once the corridor has been clear beyond ``resume_m`` for ``settle_s``, and
a stop held longer than ``blocked_after_s`` is reported (``FieldNotice``) as
blocked, with what the depth profile suggests it is.

Bins without depth (nan) straight ahead are nothing seen, unless most of the
central bins are empty at once: then something is closer than the sensor's
minimum range, and the field treats it as an obstacle at that range.

A tight turn sweeps the robot's flank into what stands beside it, out of the depth
camera's 87 degree view (a person on the tape just past a corner's vertex stands 80
degrees to the left of a robot entering the corner): the flank rangers' echoes
(``ranger_points_r``: an echo at range r may come from anywhere across the beam, so
``RANGER_POINTS`` points across it at r) join the depth returns in the corridor
test. On a straight or a gentle curve the corridor never reaches beside the robot,
so they count only where the turn carries the robot onto them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray
from protocol.robot import DepthSpec, RangerSpec
from robot_agent.hardware import RangeProfile, RangerReading

ObstacleGuess = Literal["person", "object", "robot", "obstacle"]
FieldMode = Literal["clear", "slowing", "emergency", "held"]
NoticeKind = Literal["blocked", "unblocked", "emergency_stop"]
MAX_CURVATURE_PER_M = 3.0  # [1/m] the corridor bends no tighter than this (a corner arc: 0.4 m)
TIGHT_TURN_PER_M = 1.0  # [1/m] held on a turn tighter than this, wait for a clear corridor
CLUSTER_BINS = 2  # a return counts if a bin this close on either side confirms it
CLUSTER_TOL_M = 0.05  # [m] ... with a range this close
CLUSTER_TOL_REL = 0.03  # ... or this share of the range, if larger (the noise grows as d^2)


@dataclass(frozen=True, slots=True)
class FieldSettings:
    rate_hz: float = 10.0  # depth frames the field reads per second while driving
    margin_m: float = 0.10  # [m] corridor margin each side of the widest body
    standoff_m: float = 0.40  # [m] a comfort stop ends this far short of the obstacle
    min_standoff_m: float = 0.12  # [m] a comfort stop for something that stepped in
    contact_margin_m: float = 0.05  # [m] a comfort stop ending nearer: brake hard
    reaction_s: float = 0.15  # [s] depth latency and frame period, driven blind
    decel_mps2: float = 0.5  # comfort braking (AgentSettings.accel_long_max_mps2)
    jerk_mps3: float = 1.0  # comfort jerk (AgentSettings.jerk_max_mps3)
    emergency_decel_mps2: float = 2.5  # harder, only to avoid a collision
    emergency_jerk_mps3: float = 25.0
    look_ahead_m: float = 2.5  # [m] along the arc: farther is not in the field
    resume_m: float = 0.55  # [m] clear beyond this ...
    settle_s: float = 1.0  # [s] ... this long, and the robot drives on
    blocked_after_s: float = 10.0  # [s] held this long: the dispatcher is told
    robust_rank: int = 3  # the clearance is the distance to the k-th nearest point
    empty_share: float = 0.6  # this share of central bins without depth: too close


@dataclass(frozen=True, slots=True)
class FieldNotice:
    """What the dispatcher must hear: blocked, unblocked, or an emergency stop."""

    kind: NoticeKind
    what: ObstacleGuess
    held_s: float
    clearance_m: float
    speed_mps: float
    at_r: tuple[float, float] | None = None  # [m] the nearest return, in R now (not unblocked)


def comfort_stop_distance_m(
    speed_mps: float, decel_mps2: float, jerk_mps3: float, *, braking_mps2: float = 0.0
) -> float:
    """The jerk-limited stop from speed v, already braking at ``braking_mps2`` = b >= 0:
    ramp to a at j (t1 = (a - b)/j), hold a, ramp back to 0 as v reaches 0
    (t3 = a/j, the last a^2/(2j) of speed, a^3/(6 j^2) of distance). From rest at
    b = 0 this is v^2/(2a) + v a/(2j) (module docstring)."""
    v, a, j = max(speed_mps, 0.0), decel_mps2, jerk_mps3
    if v <= 0.0:
        return 0.0
    b = min(max(braking_mps2, 0.0), a)
    t1 = (a - b) / j
    v1 = v - b * t1 - j * t1 * t1 / 2.0
    v3 = a * a / (2.0 * j)
    if v1 < v3:  # too slow for the plateau: the (longer) plateau-free bound will do
        return v * v / (2.0 * max(b, 1e-3)) if b > 0.0 else v * v / (2.0 * a) + v * a / (2.0 * j)
    d1 = v * t1 - b * t1 * t1 / 2.0 - j * t1**3 / 6.0
    return d1 + (v1 * v1 - v3 * v3) / (2.0 * a) + a**3 / (6.0 * j * j)


def confirmed_bins(ranges_m: FloatArray) -> np.ndarray:
    """Bins with a finite range that a neighbour within ``CLUSTER_BINS`` bins confirms
    (|r_i - r_j| <= max(CLUSTER_TOL_M, CLUSTER_TOL_REL r_i)): a surface, not an outlier."""
    r = np.asarray(ranges_m, dtype=np.float64)
    finite = np.isfinite(r)
    ok = np.zeros(r.shape, dtype=bool)
    tol = np.maximum(CLUSTER_TOL_M, CLUSTER_TOL_REL * np.where(finite, r, 0.0))
    n = len(r)
    for k in range(1, CLUSTER_BINS + 1):
        if k >= n:
            break
        with np.errstate(invalid="ignore"):  # inf - inf where neither bin sees anything
            agree = finite[:-k] & finite[k:] & (np.abs(r[:-k] - r[k:]) <= tol[:-k])
        ok[:-k] |= agree
        ok[k:] |= agree
    return ok


def profile_points_r(
    profile: RangeProfile, depth: DepthSpec, *, confirmed_only: bool = False
) -> FloatArray:
    """(N, 2) points in R of the profile's finite ranges (frame D sits at the mount);
    ``confirmed_only``: just those a neighbouring bin confirms (``confirmed_bins``)."""
    r = profile.ranges_m
    ok = confirmed_bins(r) if confirmed_only else np.isfinite(r)
    b = profile.bearings_rad[ok]
    return np.column_stack(
        [depth.mount_x_m + r[ok] * np.cos(b), depth.mount_y_m + r[ok] * np.sin(b)]
    )


RANGER_POINTS = 7  # points across a ranger's beam at the range of its echo


def ranger_points_r(specs: tuple[RangerSpec, ...], reading: RangerReading) -> FloatArray:
    """(N, 2) points in R where the rangers' echoes may lie (module docstring)."""
    out = []
    spread = np.linspace(-1.0, 1.0, RANGER_POINTS)
    for spec, r in zip(specs, reading.ranges_m, strict=False):
        if not math.isfinite(r):
            continue
        b = spec.yaw_rad + spec.beam_half_angle_rad * spread
        out.append(
            np.column_stack([spec.mount_x_m + r * np.cos(b), spec.mount_y_m + r * np.sin(b)])
        )
    return np.vstack(out) if out else np.zeros((0, 2))


def corridor_distances_m(
    points_r: FloatArray, *, curvature_per_m: float, half_width_m: float, front_m: float
) -> FloatArray:
    """Distance along the driven arc from the robot's front to each point inside the
    corridor (sorted, nearest first); points outside or behind are left out."""
    along, _ = corridor_hits(
        points_r, curvature_per_m=curvature_per_m, half_width_m=half_width_m, front_m=front_m
    )
    return along


def corridor_hits(
    points_r: FloatArray, *, curvature_per_m: float, half_width_m: float, front_m: float
) -> tuple[FloatArray, FloatArray]:
    """``corridor_distances_m`` and, in the same order, the (N, 2) points in R."""
    if len(points_r) == 0:
        return np.zeros(0), np.zeros((0, 2))
    k = float(np.clip(curvature_per_m, -MAX_CURVATURE_PER_M, MAX_CURVATURE_PER_M))
    x, y = points_r[:, 0], points_r[:, 1]
    if abs(k) < 1e-3:
        inside = (np.abs(y) <= half_width_m) & (x >= front_m - 0.05)
        along = x - front_m
    else:
        radius = 1.0 / abs(k)
        y = y if k > 0 else -y  # mirror a right turn onto a left one
        off = np.hypot(x, y - radius)
        swept = np.mod(np.arctan2(x, radius - y), 2.0 * math.pi)  # from the robot, ccw
        along = swept * radius - front_m
        inside = (np.abs(off - radius) <= half_width_m) & (swept <= math.pi) & (along >= -0.05)
    order = np.argsort(along[inside], kind="stable")
    return np.maximum(along[inside][order], 0.0), points_r[inside][order]


def guess_kind(points_r: FloatArray, nearest_m: float, front_m: float) -> ObstacleGuess:
    """Person (a round silhouette about a body wide), object (a flat face wider than a
    robot), else just an obstacle: all the profile can tell."""
    near = points_r[points_r[:, 0] - front_m < nearest_m + 0.3]
    if len(near) < 5:
        return "obstacle"
    order = np.argsort(near[:, 1])
    pts = near[order]
    width = float(pts[-1, 1] - pts[0, 1])
    fit = np.polyfit(pts[:, 1], pts[:, 0], 1)
    bulge = float(np.median(np.polyval(fit, pts[:, 1]) - pts[:, 0]))  # centre nearer: round
    middle = pts[len(pts) // 3 : 2 * len(pts) // 3]
    tail = max(len(pts) // 6, 1)  # a sixth of the points at each edge, at least one
    edge_x = (pts[:tail, 0].mean() + pts[-tail:, 0].mean()) / 2.0
    round_face = len(middle) > 0 and edge_x - float(middle[:, 0].mean()) > 0.05
    if 0.25 <= width <= 0.75 and round_face:
        return "person"
    if width > 0.7 and abs(bulge) < 0.02:
        return "object"  # flat and wider than a robot (the view may not hold all of it)
    return "obstacle"


@dataclass(frozen=True, slots=True)
class FieldCommand:
    """This tick's ruling: how much farther the robot may go (None: unlimited) and
    whether it must brake hard now."""

    mode: FieldMode
    free_m: float | None
    emergency: bool


class ProtectiveField:
    """The field's state between depth frames: clearance, holding, blocked reports."""

    def __init__(self, depth: DepthSpec, settings: FieldSettings | None = None) -> None:
        self.depth = depth
        self.s = settings or FieldSettings()
        self.mode: FieldMode = "clear"
        self.clearance_m = math.inf
        self.what: ObstacleGuess = "obstacle"
        self.notices: list[FieldNotice] = []
        self.held_total_s = 0.0  # time held since the agent started (for reports)
        self.emergencies = 0
        self.blocked_reports = 0
        self.frames_read = 0
        self._next_read_s = -math.inf
        self._held_since: float | None = None
        self._clear_since: float | None = None
        self._reported = False
        self._last_t: float | None = None
        self._frame_travelled_m = 0.0
        self._standoff_m = self.s.standoff_m  # of the current approach
        self._frame_at_r: tuple[float, float] | None = None  # the last frame's nearest, in R
        self._at_r: tuple[float, float] | None = None  # ... of the frame in force
        self._since_frame_m = 0.0  # driven since that frame
        self._curvature = 0.0  # [1/m] of the corridor of the last frame

    # --- the maths per frame -----------------------------------------------------------
    def measure(
        self,
        profile: RangeProfile,
        *,
        curvature_per_m: float,
        half_width_m: float,
        front_m: float,
        beside_r: FloatArray | None = None,
    ) -> float:
        """The clearance ahead in this frame (inf: clear); ``beside_r``: the flank
        rangers' points (``ranger_points_r``), which count where the turn sweeps them."""
        s = self.s
        self._curvature = curvature_per_m
        points = profile_points_r(profile, self.depth, confirmed_only=True)
        if beside_r is not None and len(beside_r):
            points = np.vstack([points, beside_r])
        along, hits = corridor_hits(
            points,
            curvature_per_m=curvature_per_m,
            half_width_m=half_width_m + s.margin_m,
            front_m=front_m,
        )
        near_enough = along <= s.look_ahead_m
        along, hits = along[near_enough], hits[near_enough]
        clearance, at = math.inf, None
        if len(along) >= s.robust_rank:
            clearance = float(along[s.robust_rank - 1])
            at = (float(hits[s.robust_rank - 1, 0]), float(hits[s.robust_rank - 1, 1]))
        central = np.abs(profile.bearings_rad) < math.radians(20.0)
        if np.mean(np.isnan(profile.ranges_m[central])) > s.empty_share:
            near = max(self.depth.mount_x_m + self.depth.min_range_m - front_m, 0.0)
            if near < clearance:
                clearance, at = near, (front_m + near, 0.0)
        self._frame_at_r = at
        if math.isfinite(clearance):
            self.what = guess_kind(points, clearance, front_m)
        return clearance

    def saw(self, what: ObstacleGuess, at_r: tuple[float, float]) -> None:
        """Another sensor's nearest return (the pivot's flank ranger), for the reports."""
        self.what, self._frame_at_r = what, at_r

    # --- the ruling per tick -----------------------------------------------------------
    def due(self, t_s: float) -> bool:
        return t_s >= self._next_read_s

    def update(
        self,
        t_s: float,
        clearance_m: float | None,
        *,
        speed_mps: float,
        travelled_m: float,
        planned_m: float | None,
        braking_mps2: float = 0.0,
    ) -> FieldCommand:
        """This tick's ruling. ``clearance_m``: a new frame's, or None between frames
        (the last one's, less what the robot travelled since: ``travelled_m`` is its
        odometry); ``planned_m``: the distance to the run's own stop, if any (a planned
        stop that already ends ``min_standoff_m`` short of the obstacle is left alone)."""
        s = self.s
        dt = 0.0 if self._last_t is None else max(t_s - self._last_t, 0.0)
        self._last_t = t_s
        if clearance_m is not None:
            self.frames_read += 1
            self._next_read_s = t_s + 1.0 / s.rate_hz
            self.clearance_m = clearance_m
            self._frame_travelled_m = travelled_m
            self._at_r = self._frame_at_r if math.isfinite(clearance_m) else None
        self._since_frame_m = max(travelled_m - self._frame_travelled_m, 0.0)
        c = self.clearance_m - self._since_frame_m
        if self.mode in ("held", "emergency"):
            return self._while_stopped(t_s, dt, c, speed_mps)
        if not math.isfinite(c) or (planned_m is not None and planned_m <= c - s.min_standoff_m):
            self.mode = "clear"
            self._standoff_m = s.standoff_m
            return FieldCommand("clear", None, False)
        comfort = comfort_stop_distance_m(
            speed_mps, s.decel_mps2, s.jerk_mps3, braking_mps2=braking_mps2
        )
        if comfort > c - s.contact_margin_m and speed_mps > 0.05:
            self.mode = "emergency"
            self.emergencies += 1
            self._notice("emergency_stop", speed_mps)
            return FieldCommand("emergency", 0.0, True)
        if self.mode == "clear":
            # a new approach: short of the stand-off if the comfort stop fits there, else
            # (something stepped in) of the minimum one, kept until the approach ends
            fits = comfort + speed_mps * s.reaction_s <= c - s.standoff_m
            self._standoff_m = s.standoff_m if fits else s.min_standoff_m
        free = max(c - self._standoff_m, 0.0)  # fixed to the obstacle: the S-curve meets it
        if free <= 0.01 and speed_mps <= 0.05:
            self._hold(t_s)
            return FieldCommand("held", 0.0, False)
        self.mode = "slowing"
        return FieldCommand("slowing", free, False)

    def reset(self, t_s: float) -> None:
        """A new run starts: nothing held over from the last one (a reported block ends)."""
        if self.mode == "held" and self._reported and self._held_since is not None:
            self._notice("unblocked", 0.0, held_s=t_s - self._held_since)
        self.mode = "clear"
        self.clearance_m = math.inf
        self._next_read_s = -math.inf
        self._held_since = self._clear_since = None
        self._reported = False
        self._standoff_m = self.s.standoff_m
        self._last_t = None
        self._at_r = None

    def stopped(self, t_s: float) -> None:
        """The hard brake brought the robot to rest: hold from now."""
        self._hold(t_s)

    def _hold(self, t_s: float) -> None:
        self._standoff_m = self.s.standoff_m
        if self.mode != "held":
            self.mode = "held"
            self._held_since = t_s
            self._clear_since = None
            self._reported = False

    def _while_stopped(self, t_s: float, dt: float, c: float, speed: float) -> FieldCommand:
        s = self.s
        if self.mode == "emergency":
            return FieldCommand("emergency", 0.0, True)
        self.held_total_s += dt
        held_since = self._held_since if self._held_since is not None else t_s
        # on a tight turn the arc's length to what stands beside the turn shrinks faster
        # than the robot drives (it swings round onto it): no creeping on, wait till clear
        resume_m = s.resume_m if abs(self._curvature) <= TIGHT_TURN_PER_M else math.inf
        if c > resume_m or (math.isinf(resume_m) and math.isinf(c)):
            self._clear_since = t_s if self._clear_since is None else self._clear_since
            if t_s - self._clear_since >= s.settle_s:
                if self._reported:
                    self._notice("unblocked", speed, held_s=t_s - held_since)
                self.mode = "clear"
                self._held_since = self._clear_since = None
                return FieldCommand("clear", None, False)
        else:
            self._clear_since = None
        if not self._reported and t_s - held_since >= s.blocked_after_s:
            self._reported = True
            self.blocked_reports += 1
            self._notice("blocked", speed, held_s=t_s - held_since)
        return FieldCommand("held", 0.0, False)

    def _notice(self, kind: NoticeKind, speed: float, held_s: float = 0.0) -> None:
        at = self._at_r
        if at is not None and kind != "unblocked":  # where it is now, in R: driven past since
            at = (at[0] - self._since_frame_m, at[1])
        else:
            at = None
        self.notices.append(FieldNotice(kind, self.what, held_s, self.clearance_m, speed, at))

    def drain(self) -> list[FieldNotice]:
        out, self.notices = self.notices, []
        return out

    @property
    def blocked_for_s(self) -> float:
        """How long the robot has been held (0 when it is not)."""
        if self.mode != "held" or self._held_since is None or self._last_t is None:
            return 0.0
        return self._last_t - self._held_since
