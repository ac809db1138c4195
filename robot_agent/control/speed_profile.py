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

from protocol.geometry import FloatArray, wrap_angle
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
        x, v, a = 0.0, self.speed_mps, self.accel_mps2
        remaining = t_s
        for duration, jerk in self.phases:
            step = min(duration, remaining)
            x, v, a = _integrate(x, v, a, jerk, step)
            remaining -= step
            if remaining <= 0.0:
                return x, v, a
        return x + v * remaining, v, 0.0

    @property
    def duration_s(self) -> float:
        return sum(duration for duration, _ in self.phases)

    @property
    def distance_m(self) -> float:
        return self.sample(self.duration_s)[0]


def lane_curvature(waypoints_g: FloatArray, lane_yaw_rad: FloatArray) -> FloatArray:
    """Signed curvature at each waypoint from the lane directions (central differences)."""
    pts = np.asarray(waypoints_g, dtype=np.float64)
    yaws = np.asarray(lane_yaw_rad, dtype=np.float64)
    if len(pts) < 2:
        return np.zeros(len(pts))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    turn = np.array([wrap_angle(float(d)) for d in np.diff(yaws)])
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
    dist = np.asarray(distances_m, dtype=np.float64)
    lim = np.asarray(limits_mps, dtype=np.float64)
    out = [SpeedConstraint(0.0, float(min(current_limit_mps, lim[0])))]
    out.extend(SpeedConstraint(float(d), float(v)) for d, v in zip(dist[:-1], lim[1:], strict=True))
    if stop_at_end:
        out.append(SpeedConstraint(float(dist[-1]), 0.0))
    return out


def s_curve(
    speed_mps: float, accel_mps2: float, end_speed_mps: float, decel_mps2: float, jerk_mps3: float
) -> JerkProfile | None:
    """The S-curve to ``end_speed_mps`` with plateau deceleration D, or None if D is too deep.

    Ramp a -> -D, hold -D, ramp -D -> 0; infeasible when the two ramps alone already
    shed more speed than there is to shed.
    """
    t1 = abs(-decel_mps2 - accel_mps2) / jerk_mps3
    j1 = -jerk_mps3 if accel_mps2 > -decel_mps2 else jerk_mps3
    v1 = speed_mps + accel_mps2 * t1 + 0.5 * j1 * t1 * t1
    t3 = decel_mps2 / jerk_mps3
    v2 = end_speed_mps + decel_mps2 * t3 / 2.0
    if v1 < v2 - 1e-12:
        return None
    t2 = (v1 - v2) / decel_mps2
    return JerkProfile(speed_mps, accel_mps2, ((t1, j1), (max(t2, 0.0), 0.0), (t3, jerk_mps3)))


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
    v_end = constraint.speed_mps
    if accel_mps2 < 0.0 and speed_mps - v_end < accel_mps2**2 / (2.0 * jerk_mps3):
        return None  # already braking hard enough to undershoot v_end: not binding
    d_feasible = math.sqrt(max(jerk_mps3 * (speed_mps - v_end) + accel_mps2**2 / 2.0, 0.0))
    hi = min(decel_max_mps2, d_feasible)
    if hi <= 1e-9:
        return None
    hardest = s_curve(speed_mps, accel_mps2, v_end, hi, jerk_mps3)
    if hardest is None:
        return None
    if hardest.distance_m >= constraint.distance_m:
        return hardest, hi
    lo = hi
    while True:  # find a plateau gentle enough to need more room than there is
        lo /= 2.0
        gentle = s_curve(speed_mps, accel_mps2, v_end, lo, jerk_mps3)
        if gentle is not None and gentle.distance_m > constraint.distance_m:
            break
        if lo < 1e-6:
            return None
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        profile = s_curve(speed_mps, accel_mps2, v_end, mid, jerk_mps3)
        if profile is not None and profile.distance_m > constraint.distance_m:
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
        reached = [c for c in constraints if c.distance_m <= self._reach(c)]
        target = min([cruise_mps, *(c.speed_mps for c in reached)])
        v_next, a_next = cruise_step(
            self.speed_mps,
            self.accel_mps2,
            target,
            dt_s,
            accel_max_mps2=self._accel_max,
            jerk_mps3=self._jerk,
        )
        travelled = 0.5 * (self.speed_mps + v_next) * dt_s
        braking: SpeedConstraint | None = None
        for c in constraints:
            if c in reached or c.speed_mps >= max(self.speed_mps, v_next):
                continue
            ahead = SpeedConstraint(c.distance_m - travelled, c.speed_mps)
            if not self._must_brake(v_next, a_next, ahead):
                continue
            plan = solve_s_curve(
                self.speed_mps,
                self.accel_mps2,
                c,
                decel_max_mps2=self._accel_max,
                jerk_mps3=self._jerk,
            )
            if plan is None:
                continue
            _, v_plan, a_plan = plan[0].sample(dt_s)
            if braking is None or v_plan < v_next:
                v_next, a_next, braking = v_plan, a_plan, c
        self.speed_mps, self.accel_mps2 = max(v_next, 0.0), a_next
        return SpeedStep(self.speed_mps, self.accel_mps2, braking)

    def _reach(self, constraint: SpeedConstraint) -> float:
        return self._stop_tolerance if constraint.speed_mps == 0.0 else 0.0

    def _must_brake(self, speed: float, accel: float, ahead: SpeedConstraint) -> bool:
        """True unless an S-curve with a plateau of at most ``brake_from`` still fits."""
        if ahead.distance_m <= 0.0:
            return True
        gap = speed - ahead.speed_mps
        if gap <= 0.0 and accel <= 0.0:
            return False
        if accel < 0.0 and gap < accel * accel / (2.0 * self._jerk):
            return False  # the current deceleration alone already undershoots
        feasible = math.sqrt(max(self._jerk * gap + accel * accel / 2.0, 0.0))
        plan = s_curve(speed, accel, ahead.speed_mps, min(self._brake_from, feasible), self._jerk)
        return plan is None or plan.distance_m >= ahead.distance_m


def _integrate(x: float, v: float, a: float, jerk: float, t: float) -> tuple[float, float, float]:
    return (
        x + v * t + a * t * t / 2.0 + jerk * t**3 / 6.0,
        v + a * t + jerk * t * t / 2.0,
        a + jerk * t,
    )
