"""Limits every controller's yaw-rate command goes through (tracker.py, step 4)."""

from __future__ import annotations

import math


def rate_limit(value: float, previous: float, max_rate: float, dt_s: float) -> float:
    """Move from ``previous`` toward ``value`` by at most ``max_rate * dt_s``."""
    step = max_rate * dt_s
    return min(max(value, previous - step), previous + step)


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
    dt_s: float,
    yaw_rate_max_radps: float,
    yaw_accel_max_radps2: float,
    accel_lat_max_mps2: float,
    jerk_lat_max_mps3: float,
) -> float:
    """Clip omega to +-min(omega_max, a_lat / v), then rate-limit it against the last step.

    The rate limit is min(alpha_max, j_lat / v): at constant speed the seat's lateral
    jerk d(v omega)/dt = v domega/dt then stays within j_lat. The magnitude bound is
    applied again after the rate limit, so a speed increase can never leave the
    previous omega above the lateral-acceleration bound.
    """
    bound = min(yaw_rate_max_radps, lateral_yaw_rate_limit(speed_mps, accel_lat_max_mps2))
    wanted = min(max(omega_radps, -bound), bound)
    rate = min(yaw_accel_max_radps2, lateral_yaw_rate_limit(speed_mps, jerk_lat_max_mps3))
    limited = rate_limit(wanted, previous_radps, rate, dt_s)
    return min(max(limited, -bound), bound)
