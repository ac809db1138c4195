"""Speed planning: curvature and braking limits, S-curves, jerk, exact stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.robot import MecanumSpec
from robot_agent.control.allocation import towing_twist
from robot_agent.control.mecanum import wheel_speeds
from robot_agent.control.speed_profile import (
    SpeedConstraint,
    SpeedPlanner,
    braking_speed_limit,
    cruise_step,
    curvature_speed_limit,
    lane_curvature,
    s_curve,
    solve_s_curve,
    towing_wheel_speed_limit,
    waypoint_constraints,
)

A_LONG, A_LAT, JERK, DT = 0.5, 0.5, 1.0, 0.02  # [m/s^2], [m/s^2], [m/s^3], [s]


def _planner() -> SpeedPlanner:
    return SpeedPlanner(
        accel_max_mps2=A_LONG, jerk_max_mps3=JERK, brake_plan_fraction=0.8, stop_tolerance_m=0.003
    )


def test_lane_curvature_of_waypoints_on_a_circle_is_one_over_radius() -> None:
    theta = np.arange(0.0, 2.0, 0.1)
    pts = np.column_stack([1.5 * np.sin(theta), 1.5 * (1 - np.cos(theta))])
    np.testing.assert_allclose(lane_curvature(pts, theta), 1 / 1.5, rtol=2e-3)
    np.testing.assert_allclose(lane_curvature(pts[:, ::-1] * [1, -1], -theta), -1 / 1.5, rtol=2e-3)


def test_curvature_speed_limit_is_sqrt_of_a_lat_over_kappa() -> None:
    limits = curvature_speed_limit(
        np.array([0.0, 2.0, -0.5]), accel_lat_max_mps2=0.5, speed_max_mps=0.6
    )
    np.testing.assert_allclose(limits, [0.6, 0.5, 0.6])


def test_towing_wheel_speed_limit_puts_the_fastest_wheel_at_its_limit() -> None:
    spec = MecanumSpec()
    kappa = 2.0
    v = float(
        towing_wheel_speed_limit(
            np.array([kappa]),
            l_v_m=0.64,
            lever_m=spec.half_wheelbase_m + spec.half_track_m,
            wheel_radius_m=spec.wheel_radius_m,
            wheel_max_radps=spec.max_wheel_speed_radps,
        )[0]
    )
    wheels = wheel_speeds(towing_twist(v, v * kappa, 0.64), spec)
    assert float(np.max(np.abs(wheels))) == pytest.approx(spec.max_wheel_speed_radps)


def test_braking_envelope() -> None:
    cons = [SpeedConstraint(1.0, 0.2), SpeedConstraint(0.25, 0.0)]
    assert braking_speed_limit(cons, 0.5) == pytest.approx(math.sqrt(0.25))
    assert braking_speed_limit([SpeedConstraint(-1.0, 0.3)], 0.5) == pytest.approx(0.3)


@given(
    v0=st.floats(0.05, 1.0),
    a0=st.floats(-0.5, 0.5),
    v_end=st.floats(0.0, 0.5),
    decel=st.floats(0.05, 0.5),
)
def test_s_curve_ends_at_the_speed_with_zero_acceleration(
    v0: float, a0: float, v_end: float, decel: float
) -> None:
    profile = s_curve(v0, a0, v_end, decel, JERK)
    if profile is None:  # the two ramps alone shed more than v0 - v_end
        assert v0 + (a0 * a0 - 2 * decel * decel) / (2 * JERK) < v_end + 1e-9 or a0 < -decel
        return
    x, v, a = profile.sample(profile.duration_s)
    assert v == pytest.approx(v_end, abs=1e-9)
    assert a == pytest.approx(0.0, abs=1e-9)
    # distance agrees with a fine numerical integration of the same phases
    ts = np.linspace(0.0, profile.duration_s, 4001)
    speeds = np.array([profile.sample(t)[1] for t in ts])
    assert x == pytest.approx(float(np.trapezoid(speeds, ts)), rel=1e-5, abs=1e-7)


@settings(max_examples=50)
@given(v0=st.floats(0.2, 0.8), v_end=st.floats(0.0, 0.15), room=st.floats(1.0, 3.0))
def test_solved_s_curve_covers_exactly_the_distance(v0: float, v_end: float, room: float) -> None:
    plateau_max = min(A_LONG, math.sqrt(JERK * (v0 - v_end)))  # D_f from rest acceleration
    hardest = s_curve(v0, 0.0, v_end, plateau_max, JERK)
    assert hardest is not None
    assert s_curve(v0, 0.0, v_end, plateau_max * 1.01, JERK) is None or plateau_max == A_LONG
    distance = hardest.distance_m * room  # more room than the hardest brake needs
    solved = solve_s_curve(
        v0, 0.0, SpeedConstraint(distance, v_end), decel_max_mps2=A_LONG, jerk_mps3=JERK
    )
    assert solved is not None
    profile, plateau = solved
    assert profile.distance_m == pytest.approx(distance, rel=1e-6)
    assert 0.0 < plateau <= plateau_max + 1e-12


def test_cruise_step_reaches_the_target_without_overshoot_within_limits() -> None:
    v, a, accels = 0.0, 0.0, []
    for _ in range(300):
        v, a = cruise_step(v, a, 0.6, DT, accel_max_mps2=A_LONG, jerk_mps3=JERK)
        accels.append(a)
        assert v <= 0.6 + 1e-12
    assert v == 0.6 and a == 0.0
    jerk = np.abs(np.diff([0.0, *accels])) / DT
    assert float(np.max(jerk)) <= JERK + 1e-9
    assert float(np.max(np.abs(accels))) <= A_LONG + 1e-12


def _path(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(arc length, curvature) of waypoints every 0.15 m: arc then straight, or straight-arc-straight."""
    s = np.arange(0.0, 6.0 + 1e-9, 0.15)
    kappa = np.zeros_like(s)
    if kind == "arc-then-straight":
        kappa[s < 1.8] = 1 / 0.6
    else:
        kappa[(s >= 1.8) & (s < 3.3)] = 1 / 0.6
    return s, kappa


@pytest.mark.parametrize("kind", ["arc-then-straight", "straight-arc-straight"])
def test_planner_respects_every_comfort_limit_and_stops_within_5_mm(kind: str) -> None:
    s_wp, kappa_wp = _path(kind)
    limits = curvature_speed_limit(kappa_wp, accel_lat_max_mps2=A_LAT, speed_max_mps=0.6)
    stop_at = 5.5
    planner, x, v_prev = _planner(), 0.0, 0.0
    xs, vs, accs = [], [], []
    for _ in range(5000):
        ahead = s_wp > x
        i = int(np.argmax(ahead))
        cons = waypoint_constraints(
            s_wp[ahead] - x,
            limits[ahead],
            current_limit_mps=float(limits[i - 1]) if i else math.inf,
        )
        cons.append(SpeedConstraint(stop_at - x, 0.0))
        step = planner.step(cons, 0.6, DT)
        x += 0.5 * (v_prev + step.speed_mps) * DT
        v_prev = step.speed_mps
        xs.append(x)
        vs.append(step.speed_mps)
        accs.append(step.accel_mps2)
        if step.speed_mps == 0.0 and x > 1.0:
            break
    xs_a, vs_a, accs_a = np.array(xs), np.array(vs), np.array(accs)
    true_kappa = np.interp(xs_a, s_wp, kappa_wp, right=0.0)
    on_arc = np.array([kappa_wp[max(int(np.searchsorted(s_wp, p, "right")) - 1, 0)] for p in xs_a])
    lateral = vs_a**2 * np.maximum(true_kappa, on_arc)
    assert float(np.max(lateral)) <= A_LAT * 1.001
    assert float(np.max(np.abs(accs_a))) <= A_LONG + 1e-9
    assert float(np.max(np.abs(np.diff(accs_a)))) / DT <= JERK + 1e-6
    assert float(np.max(vs_a)) == pytest.approx(0.6)  # the straight is driven at cruise speed
    assert abs(x - stop_at) < 0.005, f"stopped {1000 * (x - stop_at):+.1f} mm from the mark"
    assert float(np.max(xs_a)) <= stop_at + 0.003  # never beyond the mark by more than 3 mm


def test_planner_stops_at_the_end_of_the_waypoints() -> None:
    planner, x, v_prev = _planner(), 0.0, 0.0
    end = 1.2
    for _ in range(2000):
        cons = waypoint_constraints(np.array([end - x]), np.array([0.6]))
        step = planner.step(cons, 0.6, DT)
        x += 0.5 * (v_prev + step.speed_mps) * DT
        v_prev = step.speed_mps
        if step.speed_mps == 0.0 and x > 0.1:
            break
    assert abs(x - end) < 0.003


def test_planner_follows_a_wheel_saturation_cap() -> None:
    planner = _planner()
    for _ in range(200):
        planner.step([], 0.6, DT)
    planner.cap(0.4)
    assert planner.speed_mps == 0.4 and planner.accel_mps2 <= 0.0
    planner.cap(0.5)  # a cap above the current speed changes nothing
    assert planner.speed_mps == 0.4
