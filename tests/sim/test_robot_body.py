"""Robot body: exact SE(2) integration and the motors' speed and acceleration limits."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.geometry import Pose2D
from protocol.robot import MecanumSpec
from sim.robot_body import RobotBody, compose, integrate_twist, relative


def test_constant_twist_traces_the_exact_arc() -> None:
    # 1 m/s forward, 1 rad/s left for pi seconds: a half circle of radius 1 m
    x, y, yaw = integrate_twist((0.0, 0.0, 0.0), (1.0, 0.0, 1.0), math.pi)
    assert (x, y) == pytest.approx((0.0, 2.0), abs=1e-12)
    assert abs(yaw) == pytest.approx(math.pi, abs=1e-12)


def test_straight_and_sideways_limit() -> None:
    assert integrate_twist((1.0, 2.0, math.pi / 2), (0.5, 0.2, 0.0), 2.0) == pytest.approx(
        (1.0 - 0.4, 2.0 + 1.0, math.pi / 2)
    )


@settings(max_examples=40, deadline=None)
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-2, 2), st.integers(2, 50))
def test_one_big_step_equals_many_small_ones(vx: float, vy: float, wz: float, n: int) -> None:
    twist = (vx, vy, wz)
    big = integrate_twist((3.0, -1.0, 0.4), twist, 0.5)
    small = (3.0, -1.0, 0.4)
    for _ in range(n):
        small = integrate_twist(small, twist, 0.5 / n)
    assert small[:2] == pytest.approx(big[:2], abs=1e-9)
    assert math.remainder(small[2] - big[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_compose_and_relative_agree_with_pose2d() -> None:
    a, b = (1.0, 2.0, 0.3), (-0.5, 0.7, -1.2)
    ref = Pose2D(*a).compose(Pose2D(*b))
    assert compose(a, b) == pytest.approx((ref.x_m, ref.y_m, ref.yaw_rad))
    assert compose(a, relative(a, b)) == pytest.approx(b)


def test_wheels_ramp_at_the_acceleration_limit_and_clip_at_the_speed_limit() -> None:
    spec = MecanumSpec()  # 30 rad/s, 60 rad/s^2
    body = RobotBody(spec, Pose2D())
    body.command((100.0, 100.0, 100.0, 100.0))
    assert body.command_radps == (30.0, 30.0, 30.0, 30.0)
    for _ in range(10):  # 0.1 s
        body.integrate(body.update_wheels(0.01), 0.01)
    assert body.wheel_radps == pytest.approx((6.0,) * 4)
    for _ in range(100):
        body.integrate(body.update_wheels(0.01), 0.01)
    assert body.wheel_radps == pytest.approx((30.0,) * 4)
    # 0.5 s ramp (0.375 m) then 0.6 s at 1.5 m/s (0.9 m)
    assert body.pose[0] == pytest.approx(0.375 + 0.9, abs=0.01)
    assert body.odometer_m == pytest.approx(body.pose[0])
    assert body.wheel_travel_m == pytest.approx(body.pose[0])
