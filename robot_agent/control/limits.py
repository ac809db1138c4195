"""Limits every controller's yaw-rate command goes through (tracker.py, step 4), and the
jerk-limited step the speed profile shares."""

from __future__ import annotations

import math


def rate_limit(value: float, previous: float, max_rate: float, dt_s: float) -> float:
    """Move from ``previous`` toward ``value`` by at most ``max_rate * dt_s``."""
    step = max_rate * dt_s
    return min(max(value, previous - step), previous + step)


def jerk_limited_step(
    value: float,
    rate: float,
    target: float,
    dt_s: float,
    *,
    rate_max: float,
    jerk_max: float,
    rate_min: float | None = None,
) -> tuple[float, float]:
    """One step of a signal toward ``target`` with bounded rate and rate of change.

    The rate stays in [rate_min, rate_max] (rate_min defaults to -rate_max; the
    interval must contain 0). The next rate r' is the largest one, toward the
    target, from which ramping back to zero at j_max still ends at the target:
    x + (r + r') dt / 2 + r'^2 / (2 j) = target (trapezoidal update; the discrete
    ramp-down adds exactly r'^2 / (2 j)), so the signal never overshoots.
    Returns (value, rate) after the step.
    """
    lo = -rate_max if rate_min is None else rate_min
    gap = target - value
    step = jerk_max * dt_s
    if abs(gap) <= step * dt_s and abs(rate) <= step:
        return target, 0.0  # within one jerk step of the target: settle
    sign = 1.0 if gap > 0.0 or (gap == 0.0 and rate < 0.0) else -1.0
    toward, away = (rate_max, -lo) if sign > 0.0 else (-lo, rate_max)
    room, along = abs(gap), sign * rate  # work in the direction of the gap
    disc = dt_s * dt_s / 4.0 + 2.0 * (room - along * dt_s / 2.0) / jerk_max
    best = jerk_max * (-dt_s / 2.0 + math.sqrt(disc)) if disc >= 0.0 else -math.inf
    chosen = min(best, toward, along + step)
    chosen = max(chosen, along - step, -away)
    new_rate = sign * chosen
    new_value = value + 0.5 * (rate + new_rate) * dt_s
    if (new_value - target) * sign > 0.0:
        new_value = target  # would cross the target: land on it
        # stop here only if stopping is itself within the jerk bound: the last ramp-down
        # step may leave a rate just above one jerk step (rounding, or a start off the
        # ramp), which the settle branch above then takes to zero on the next step
        if abs(rate) <= step:
            new_rate = 0.0
    return new_value, new_rate


def lateral_yaw_rate_limit(speed_mps: float, accel_lat_max_mps2: float) -> float:
    """|omega| <= a_lat_max / |v|: the seat's lateral acceleration v_w omega_w stays in bounds."""
    if speed_mps == 0.0:
        return math.inf
    return accel_lat_max_mps2 / abs(speed_mps)


def limit_yaw_rate(
    omega_radps: float,
    speed_mps: float,
    *,
    previous_radps: float,
    previous_rate_radps2: float,
    dt_s: float,
    yaw_rate_max_radps: float,
    yaw_accel_max_radps2: float,
    yaw_jerk_max_radps3: float,
    accel_lat_max_mps2: float,
    jerk_lat_max_mps3: float,
    seat_offset_m: float = 0.0,
) -> tuple[float, float]:
    """Clip omega to +-min(omega_max, a_lat / v), then shape it: (omega, domega/dt).

    The yaw acceleration is bounded by min(alpha_max, j_lat / v), so that at constant
    speed the axle's lateral jerk v domega/dt stays within j_lat, and its change by
    ``yaw_jerk_max_radps3``. A seat ``seat_offset_m`` ahead of the axle of a rigid
    body turning at omega feels the lateral acceleration v omega + d domega/dt, so
    domega/dt is further kept in [(-a_lat - v omega) / d, (a_lat - v omega) / d].
    The magnitude bound is applied again afterwards, so a speed increase can never
    leave omega above the lateral-acceleration bound.
    """
    bound = min(yaw_rate_max_radps, lateral_yaw_rate_limit(speed_mps, accel_lat_max_mps2))
    wanted = min(max(omega_radps, -bound), bound)
    hi = min(yaw_accel_max_radps2, lateral_yaw_rate_limit(speed_mps, jerk_lat_max_mps3))
    lo = -hi
    if seat_offset_m > 0.0 and math.isfinite(accel_lat_max_mps2):
        axle = speed_mps * previous_radps  # v omega, the axle's lateral acceleration
        hi = min(hi, max((accel_lat_max_mps2 - axle) / seat_offset_m, 0.0))
        lo = max(lo, min((-accel_lat_max_mps2 - axle) / seat_offset_m, 0.0))
    omega, rate = jerk_limited_step(
        previous_radps,
        min(max(previous_rate_radps2, lo), hi),
        wanted,
        dt_s,
        rate_max=hi,
        rate_min=lo,
        jerk_max=yaw_jerk_max_radps3,
    )
    return min(max(omega, -bound), bound), rate


def shape_course(
    target_rad: float,
    previous_rad: float,
    previous_rate_radps: float,
    dt_s: float,
    *,
    rate_max_radps: float,
    accel_max_radps2: float,
) -> tuple[float, float]:
    """Turn a direction of travel in G toward ``target_rad`` with bounded rate and
    angular acceleration (jerk_limited_step on the wrapped difference); returns
    (direction, rate). A holonomic robot could change its course instantly; the
    paper's course jumps whenever the target waypoint advances, so it is shaped."""
    gap = math.atan2(math.sin(target_rad - previous_rad), math.cos(target_rad - previous_rad))
    moved, rate = jerk_limited_step(
        0.0, previous_rate_radps, gap, dt_s, rate_max=rate_max_radps, jerk_max=accel_max_radps2
    )
    turned = previous_rad + moved
    return math.atan2(math.sin(turned), math.cos(turned)), rate
