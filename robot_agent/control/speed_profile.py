"""Speed planning along the upcoming waypoints, within a seated patient's comfort limits.

Three limits, all in docs/control.md:

- curvature: v <= sqrt(a_lat_max / |kappa|) keeps the seat's lateral acceleration
  v_w * omega_w = v^2 kappa within a_lat_max; kappa comes from the waypoints' lane
  directions, kappa_i = wrap(psi_{i+1} - psi_{i-1}) / (s_{i+1} - s_{i-1});
- braking: a speed v_i required at distance d_i ahead bounds the speed now by
  v^2 <= v_i^2 + 2 a d_i (the look-ahead envelope);
- jerk: acceleration changes by at most j_max per second.

The envelope alone lags behind a jerk-limited vehicle, which would arrive too fast
and overshoot a stop. So a constraint (d_i, v_i) is met by an S-curve: acceleration
ramps to -D at -j_max, holds, and ramps back to 0 at +j_max exactly as the speed
reaches v_i. The plateau D is solved each step (bisection) so that the S-curve
covers exactly d_i; re-solving from the measured distance absorbs discretisation
and odometry errors, which is what stops the robot within millimetres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray
from robot_agent.control.limits import jerk_limited_step


@dataclass(frozen=True, slots=True)
class SpeedConstraint:
    """Be at most ``speed_mps`` once ``distance_m`` further along the path."""

    distance_m: float
    speed_mps: float


@dataclass(frozen=True, slots=True)
class JerkProfile:
    """Piecewise-constant jerk from (speed, accel): phases of (duration_s, jerk_mps3)."""

    speed_mps: float
    accel_mps2: float
    phases: tuple[tuple[float, float], ...]

    def sample(self, t_s: float) -> tuple[float, float, float]:
        """(distance, speed, accel) after ``t_s``; holds the final speed afterwards."""
        return _sample(self.speed_mps, self.accel_mps2, self.phases, t_s)

    @property
    def duration_s(self) -> float:
        return sum(duration for duration, _ in self.phases)

    @property
    def distance_m(self) -> float:
        return self.sample(self.duration_s)[0]


def _sample(
    speed_mps: float, accel_mps2: float, phases: tuple[tuple[float, float], ...], t_s: float
) -> tuple[float, float, float]:
    """``JerkProfile.sample`` without the object: x += v t + a t^2/2 + j t^3/6 per phase."""
    x, v, a = 0.0, speed_mps, accel_mps2
    remaining = t_s
    for duration, jerk in phases:
        step = remaining if remaining < duration else duration
        x, v, a = (
            x + v * step + a * step * step / 2.0 + jerk * step**3 / 6.0,
            v + a * step + jerk * step * step / 2.0,
            a + jerk * step,
        )
        remaining -= step
        if remaining <= 0.0:
            return x, v, a
    return x + v * remaining, v, 0.0


def lane_curvature(waypoints_g: FloatArray, lane_yaw_rad: FloatArray) -> FloatArray:
    """Signed curvature at each waypoint from the lane directions (central differences)."""
    pts = np.asarray(waypoints_g, dtype=np.float64)
    yaws = np.asarray(lane_yaw_rad, dtype=np.float64)
    if len(pts) < 2:
        return np.zeros(len(pts))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    turn = (np.diff(yaws) + math.pi) % (2.0 * math.pi) - math.pi  # wrap_angle, elementwise
    seg_kappa = turn / np.maximum(np.diff(s), 1e-9)  # curvature of each segment
    kappa = np.empty(len(pts))
    kappa[0], kappa[-1] = seg_kappa[0], seg_kappa[-1]
    # central difference at interior points: the average of the two adjacent segments,
    # weighted by their lengths
    lengths = np.diff(s)
    kappa[1:-1] = (turn[:-1] + turn[1:]) / np.maximum(lengths[:-1] + lengths[1:], 1e-9)
    return kappa


def curvature_speed_limit(
    kappa: FloatArray, *, accel_lat_max_mps2: float, speed_max_mps: float
) -> FloatArray:
    """v <= sqrt(a_lat_max / |kappa|), capped at the cruise speed."""
    k = np.abs(np.asarray(kappa, dtype=np.float64))
    with np.errstate(divide="ignore"):
        limit = np.sqrt(accel_lat_max_mps2 / k)
    return np.minimum(limit, speed_max_mps)


def towing_wheel_speed_limit(
    kappa: FloatArray,
    *,
    l_v_m: float,
    lever_m: float,
    wheel_radius_m: float,
    wheel_max_radps: float,
) -> FloatArray:
    """The towing speed at which the fastest wheel just reaches its limit on curvature kappa.

    With vy = l_v omega and wz = omega, the fastest wheel turns at
    (v + l_v |omega| + L |omega|) / R_w = v (1 + (l_v + L) |kappa|) / R_w.
    """
    k = np.abs(np.asarray(kappa, dtype=np.float64))
    return wheel_radius_m * wheel_max_radps / (1.0 + (l_v_m + lever_m) * k)


def braking_speed_limit(constraints: list[SpeedConstraint], accel_mps2: float) -> float:
    """min_i sqrt(v_i^2 + 2 a d_i): the fastest speed from which every constraint is reachable."""
    limit = math.inf
    for c in constraints:
        limit = min(limit, math.sqrt(c.speed_mps**2 + 2.0 * accel_mps2 * max(c.distance_m, 0.0)))
    return limit


def waypoint_constraints(
    distances_m: FloatArray,
    limits_mps: FloatArray,
    *,
    current_limit_mps: float = math.inf,
    stop_at_end: bool = True,
) -> list[SpeedConstraint]:
    """Constraints for the waypoints ahead: the k-th limit holds from waypoint k-1 on.

    ``distances_m[k]`` is the along-path distance to the k-th waypoint ahead and
    ``limits_mps[k]`` its speed limit. A waypoint's curvature describes the segments
    on both sides of it, so its limit starts one waypoint early (for the first one:
    now, together with ``current_limit_mps``, the limit of the waypoint just passed).
    With ``stop_at_end`` the robot stops at the last waypoint: it never drives past
    what it has seen (paper Algorithm 1: v_w = 0 once every waypoint is used).
    """
    distances, speeds = waypoint_limits(
        distances_m, limits_mps, current_limit_mps=current_limit_mps, stop_at_end=stop_at_end
    )
    return list(map(SpeedConstraint, distances, speeds))


def waypoint_limits(
    distances_m: FloatArray,
    limits_mps: FloatArray,
    *,
    current_limit_mps: float = math.inf,
    stop_at_end: bool = True,
) -> tuple[list[float], list[float]]:
    """``waypoint_constraints`` as two lists, distances and speeds (``SpeedPlanner.step_at``)."""
    dist: list[float] = np.asarray(distances_m, dtype=np.float64).tolist()
    lim: list[float] = np.asarray(limits_mps, dtype=np.float64).tolist()
    distances = [0.0, *dist[:-1]]
    speeds = [min(current_limit_mps, lim[0]), *lim[1:]]
    if stop_at_end:
        distances.append(dist[-1])
        speeds.append(0.0)
    return distances, speeds


def s_curve(
    speed_mps: float, accel_mps2: float, end_speed_mps: float, decel_mps2: float, jerk_mps3: float
) -> JerkProfile | None:
    """The S-curve to ``end_speed_mps`` with plateau deceleration D, or None if D is too deep.

    Ramp a -> -D, hold -D, ramp -D -> 0; infeasible when the two ramps alone already
    shed more speed than there is to shed.
    """
    phases = _s_curve_phases(speed_mps, accel_mps2, end_speed_mps, decel_mps2, jerk_mps3)
    return None if phases is None else JerkProfile(speed_mps, accel_mps2, phases)


def _s_curve_phases(
    speed_mps: float, accel_mps2: float, end_speed_mps: float, decel_mps2: float, jerk_mps3: float
) -> tuple[tuple[float, float], ...] | None:
    """The phases of ``s_curve``: t1 = |-D - a| / J, t3 = D / J, t2 = (v1 - v2) / D."""
    t1 = abs(-decel_mps2 - accel_mps2) / jerk_mps3
    j1 = -jerk_mps3 if accel_mps2 > -decel_mps2 else jerk_mps3
    v1 = speed_mps + accel_mps2 * t1 + 0.5 * j1 * t1 * t1
    t3 = decel_mps2 / jerk_mps3
    v2 = end_speed_mps + decel_mps2 * t3 / 2.0
    if v1 < v2 - 1e-12:
        return None
    t2 = (v1 - v2) / decel_mps2
    return ((t1, j1), (max(t2, 0.0), 0.0), (t3, jerk_mps3))


def _s_curve_distance(
    speed_mps: float, accel_mps2: float, end_speed_mps: float, decel_mps2: float, jerk_mps3: float
) -> float | None:
    """``s_curve(...).distance_m`` without building the profile (the planner's inner loop)."""
    phases = _s_curve_phases(speed_mps, accel_mps2, end_speed_mps, decel_mps2, jerk_mps3)
    if phases is None:
        return None
    duration = phases[0][0] + phases[1][0] + phases[2][0]
    return _sample(speed_mps, accel_mps2, phases, duration)[0]


def solve_s_curve(
    speed_mps: float,
    accel_mps2: float,
    constraint: SpeedConstraint,
    *,
    decel_max_mps2: float,
    jerk_mps3: float,
) -> tuple[JerkProfile, float] | None:
    """The S-curve meeting ``constraint`` exactly, with its plateau D; None if not yet needed.

    Feasible plateaus form (0, D_f], D_f = sqrt(J (v - v_end) + a^2 / 2); the distance
    shrinks as D grows. If even min(D_f, D_max) needs more room than there is, that
    hardest S-curve is returned (the constraint is then missed as little as possible).
    """
    v_end, room = constraint.speed_mps, constraint.distance_m
    if accel_mps2 < 0.0 and speed_mps - v_end < accel_mps2**2 / (2.0 * jerk_mps3):
        return None  # already braking hard enough to undershoot v_end: not binding
    d_feasible = math.sqrt(max(jerk_mps3 * (speed_mps - v_end) + accel_mps2**2 / 2.0, 0.0))
    hi = min(decel_max_mps2, d_feasible)
    if hi <= 1e-9:
        return None
    hardest = _s_curve_distance(speed_mps, accel_mps2, v_end, hi, jerk_mps3)
    if hardest is None:
        return None
    if hardest < room:
        lo = hi
        while True:  # find a plateau gentle enough to need more room than there is
            lo /= 2.0
            gentle = _s_curve_distance(speed_mps, accel_mps2, v_end, lo, jerk_mps3)
            if gentle is not None and gentle > room:
                break
            if lo < 1e-6:
                return None
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            needed = _s_curve_distance(speed_mps, accel_mps2, v_end, mid, jerk_mps3)
            if needed is not None and needed > room:
                lo = mid
            else:
                hi = mid
    final = s_curve(speed_mps, accel_mps2, v_end, hi, jerk_mps3)
    return (final, hi) if final is not None else None


def cruise_step(
    speed_mps: float,
    accel_mps2: float,
    target_mps: float,
    dt_s: float,
    *,
    accel_max_mps2: float,
    jerk_mps3: float,
) -> tuple[float, float]:
    """One jerk-limited step toward a target speed, never overshooting it or reversing."""
    speed, accel = jerk_limited_step(
        speed_mps, accel_mps2, target_mps, dt_s, rate_max=accel_max_mps2, jerk_max=jerk_mps3
    )
    return max(speed, 0.0), accel


@dataclass(frozen=True, slots=True)
class SpeedStep:
    """The planned speed and acceleration for the next control step."""

    speed_mps: float
    accel_mps2: float
    braking_for: SpeedConstraint | None  # the constraint an S-curve is meeting, if any


class SpeedPlanner:
    """Jerk-limited speed state: cruise toward a cap, brake on S-curves for what lies ahead."""

    def __init__(
        self,
        *,
        accel_max_mps2: float,
        jerk_max_mps3: float,
        brake_plan_fraction: float,
        stop_tolerance_m: float,
    ) -> None:
        self._accel_max = accel_max_mps2
        self._jerk = jerk_max_mps3
        self._brake_from = brake_plan_fraction * accel_max_mps2
        self._stop_tolerance = stop_tolerance_m
        self.speed_mps = 0.0
        self.accel_mps2 = 0.0

    def reset(self, speed_mps: float = 0.0) -> None:
        self.speed_mps, self.accel_mps2 = max(speed_mps, 0.0), 0.0

    def cap(self, speed_mps: float) -> None:
        """The chassis could not deliver the planned speed (wheel saturation): follow it."""
        if speed_mps < self.speed_mps:
            self.speed_mps, self.accel_mps2 = max(speed_mps, 0.0), min(self.accel_mps2, 0.0)

    def step(self, constraints: list[SpeedConstraint], cruise_mps: float, dt_s: float) -> SpeedStep:
        """Advance one step: cruise unless some constraint ahead now needs its S-curve.

        A constraint triggers braking once, from the state cruising would reach, it
        could only be met with a plateau of at least ``brake_plan_fraction`` of the
        limit; the S-curve is then re-solved from the current state.
        """
        distances = [c.distance_m for c in constraints]
        speeds = [c.speed_mps for c in constraints]
        braking = self._advance(distances, speeds, cruise_mps, dt_s)
        return SpeedStep(
            self.speed_mps, self.accel_mps2, None if braking is None else constraints[braking]
        )

    def step_at(
        self, distances_m: list[float], speeds_mps: list[float], cruise_mps: float, dt_s: float
    ) -> SpeedStep:
        """``step`` for the constraints (distances_m[k], speeds_mps[k]), without building
        them (the tracker's fifty steps a second)."""
        braking = self._advance(distances_m, speeds_mps, cruise_mps, dt_s)
        return SpeedStep(
            self.speed_mps,
            self.accel_mps2,
            None if braking is None else SpeedConstraint(distances_m[braking], speeds_mps[braking]),
        )

    def _advance(
        self, distances_m: list[float], speeds_mps: list[float], cruise_mps: float, dt_s: float
    ) -> int | None:
        """One step of ``step``; returns the index of the constraint braked for, if any."""
        tolerance = self._stop_tolerance
        # reached: within its reach (the stop tolerance for a stop, else 0 m)
        reached = [
            d <= (tolerance if v == 0.0 else 0.0)
            for d, v in zip(distances_m, speeds_mps, strict=True)
        ]
        target = cruise_mps
        for v, hit in zip(speeds_mps, reached, strict=True):
            if hit and v < target:
                target = v
        v_next, a_next = cruise_step(
            self.speed_mps,
            self.accel_mps2,
            target,
            dt_s,
            accel_max_mps2=self._accel_max,
            jerk_mps3=self._jerk,
        )
        travelled = 0.5 * (self.speed_mps + v_next) * dt_s
        braking: int | None = None
        top = max(self.speed_mps, v_next)
        for k, hit in enumerate(reached):
            v_end = speeds_mps[k]
            if hit or v_end >= top:
                continue
            if not self._must_brake(v_next, a_next, distances_m[k] - travelled, v_end):
                continue
            plan = solve_s_curve(
                self.speed_mps,
                self.accel_mps2,
                SpeedConstraint(distances_m[k], v_end),
                decel_max_mps2=self._accel_max,
                jerk_mps3=self._jerk,
            )
            if plan is None:
                continue
            _, v_plan, a_plan = plan[0].sample(dt_s)
            if braking is None or v_plan < v_next:
                v_next, a_next, braking = v_plan, a_plan, k
        self.speed_mps, self.accel_mps2 = max(v_next, 0.0), a_next
        return braking

    def _must_brake(self, speed: float, accel: float, ahead_m: float, end_mps: float) -> bool:
        """True unless an S-curve to ``end_mps`` with a plateau of at most ``brake_from``
        still fits in the ``ahead_m`` left."""
        if ahead_m <= 0.0:
            return True
        gap = speed - end_mps
        if gap <= 0.0 and accel <= 0.0:
            return False
        if accel < 0.0 and gap < accel * accel / (2.0 * self._jerk):
            return False  # the current deceleration alone already undershoots
        feasible = math.sqrt(max(self._jerk * gap + accel * accel / 2.0, 0.0))
        needed = _s_curve_distance(
            speed, accel, end_mps, min(self._brake_from, feasible), self._jerk
        )
        return needed is None or needed >= ahead_m
