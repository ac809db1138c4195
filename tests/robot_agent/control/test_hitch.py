"""The hitch of a crooked grip: the allocation that moves the chair without slip, and the
estimate of the chair's yaw on the pads from the robot's own motion."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.control.allocation import towing_twist
from robot_agent.control.hitch import (
    HitchEstimator,
    axle_slip_mps,
    hitch_from_grip,
    hitched_towing_twist,
    straight_hitch,
)

CHAIR = WHEELCHAIR_CATALOG["standard-18"]


def test_a_straight_hitch_gives_the_papers_allocation() -> None:
    twist = hitched_towing_twist(0.5, 0.3, straight_hitch(CHAIR.l_v_m))
    np.testing.assert_allclose(twist, towing_twist(0.5, 0.3, CHAIR.l_v_m))


@pytest.mark.parametrize("yaw_deg", [-8.0, -3.0, 0.0, 4.0, 10.0])
def test_the_hitched_twist_never_shoves_the_axle_sideways(yaw_deg: float) -> None:
    hitch = hitch_from_grip(CHAIR.l_v_m, CHAIR.caster_offset_m, 0.012, math.radians(yaw_deg))
    for v, w in [(0.6, 0.0), (0.3, 0.4), (0.0, -0.3), (-0.1, 0.2)]:
        assert axle_slip_mps(hitched_towing_twist(v, w, hitch), hitch) == pytest.approx(
            0.0, abs=1e-12
        )
    # the paper's A c_w with the same chair slides the axle at v sin(phi)
    slip = axle_slip_mps(towing_twist(0.6, 0.0, CHAIR.l_v_m), hitch)
    assert slip == pytest.approx(-0.6 * math.sin(math.radians(yaw_deg)), abs=1e-9)


def test_hitch_from_grip_keeps_the_casters_where_the_stopper_holds_them() -> None:
    c = CHAIR.caster_offset_m
    hitch = hitch_from_grip(CHAIR.l_v_m, c, 0.02, math.radians(6.0))
    mid = hitch.compose(Pose2D(c, 0.0, 0.0))  # the caster midpoint, c ahead of W along W's x
    assert (mid.x_m, mid.y_m) == pytest.approx((c - CHAIR.l_v_m, 0.02))
    assert hitch_from_grip(CHAIR.l_v_m, c, 0.0, 0.0) == straight_hitch(CHAIR.l_v_m)


def _tow(true: Pose2D, yaw_rates: list[float], *, noise_m: float, seed: int) -> HitchEstimator:
    """Move a chair gripped at ``true`` without slip (axle along its own x at 0.6 m/s),
    feed the estimator the robot poses at 50 Hz with white position noise."""
    rng = random.Random(seed)
    est = HitchEstimator(straight_hitch(CHAIR.l_v_m), caster_offset_m=CHAIR.caster_offset_m)
    chair = Pose2D(3.0, 2.0, 0.4)
    dt = 0.02
    t = 0.0
    for w in yaw_rates:
        chair = chair.compose(Pose2D(0.6 * dt, 0.0, w * dt))
        t += dt
        robot = chair.compose(true.inverse())
        seen = Pose2D(
            robot.x_m + rng.gauss(0.0, noise_m),
            robot.y_m + rng.gauss(0.0, noise_m),
            robot.yaw_rad + rng.gauss(0.0, 0.002),
        )
        est.update(t, seen)
    return est


@pytest.mark.parametrize("yaw_deg", [-6.0, 2.5, 8.0])
def test_the_estimate_finds_the_chair_yaw_within_two_metres(yaw_deg: float) -> None:
    true = hitch_from_grip(CHAIR.l_v_m, CHAIR.caster_offset_m, 0.0, math.radians(yaw_deg))
    # 3.4 s at 0.6 m/s: straight, then into a 1 m radius turn
    rates = [0.0] * 100 + [0.6] * 70
    est = _tow(true, rates, noise_m=0.002, seed=1)
    assert math.degrees(est.yaw_rad) == pytest.approx(yaw_deg, abs=0.75)
    assert (est.r_t_w.x_m, est.r_t_w.y_m) == pytest.approx((true.x_m, true.y_m), abs=0.005)
    assert est.distance_m == pytest.approx(0.6 * 170 * 0.02, rel=0.1)


def test_standing_or_pivoting_teaches_the_estimate_nothing() -> None:
    true = hitch_from_grip(CHAIR.l_v_m, CHAIR.caster_offset_m, 0.0, math.radians(5.0))
    est = HitchEstimator(straight_hitch(CHAIR.l_v_m), caster_offset_m=CHAIR.caster_offset_m)
    chair = Pose2D(1.0, 1.0, 0.0)
    for k in range(200):  # pivot about the axle: the W origin stays put
        chair = Pose2D(chair.x_m, chair.y_m, chair.yaw_rad + 0.3 * 0.02)
        est.update(0.02 * k, chair.compose(true.inverse()))
    assert est.yaw_rad == 0.0 and est.samples == 0
