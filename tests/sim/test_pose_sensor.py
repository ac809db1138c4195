"""T265 model: readings of G_T_C2, drift that grows with distance, determinism per seed."""

from __future__ import annotations

import itertools
import math
import statistics

import pytest

from protocol.robot import PoseSensorSpec
from sim.pose_sensor import PoseSensor

STEP_M = 0.01  # [m] robot moves 1 cm per 10 ms step (1 m/s)


def drive_straight(sensor: PoseSensor, metres: float, *, t0: float = 0.0) -> float:
    """Feed a robot driving along +x from the origin; returns the last time stamp."""
    n = round(metres / STEP_M)
    t = t0
    for i in range(1, n + 1):
        t = t0 + i * 0.01
        sensor.update((i * STEP_M, 0.0, 0.0), t)
    return t


def error_after(seed: int, metres: float) -> float:
    sensor = PoseSensor(PoseSensorSpec(), (0.0, 0.0, 0.0), seed=seed)
    drive_straight(sensor, metres)
    return sensor.estimate_error()[0]


@pytest.mark.slow
def test_drift_grows_with_distance_driven() -> None:
    seeds = range(30)
    at_5 = statistics.mean(error_after(s, 5.0) for s in seeds)
    at_50 = statistics.mean(error_after(s, 50.0) for s in seeds)
    assert at_50 > 3.0 * at_5, (at_5, at_50)
    # T265-like: centimetres after 5 m, decimetres after 50 m (about 1 % of distance)
    assert 0.005 < at_5 < 0.1
    assert 0.1 < at_50 < 2.0


def test_no_drift_while_standing_still() -> None:
    sensor = PoseSensor(PoseSensorSpec(), (2.0, 3.0, 0.5), seed=1)
    for i in range(1000):
        sensor.update((2.0, 3.0, 0.5), i * 0.01)
    assert sensor.estimate_error() == (0.0, 0.0)


def test_same_seed_same_readings_other_seed_different() -> None:
    def readings(seed: int) -> list[tuple[float, float, float]]:
        sensor = PoseSensor(PoseSensorSpec(), (0.0, 0.0, 0.0), seed=seed)
        out = []
        for i in range(1, 301):
            sensor.update((i * STEP_M, 0.001 * i, 0.002 * i), i * 0.01)
            p = sensor.reading.g_T_c2
            out.append((p.x_m, p.y_m, p.yaw_rad))
        return out

    assert readings(7) == readings(7)
    assert readings(7) != readings(8)


def test_reading_is_the_sensor_frame_c2_not_the_robot_centre() -> None:
    spec = PoseSensorSpec(position_noise_m=0.0, yaw_noise_rad=0.0)
    sensor = PoseSensor(spec, (1.0, 1.0, math.pi / 2), seed=0)
    pose = sensor.reading.g_T_c2
    # C2 sits 0.22 m ahead of the centre; the robot faces +y
    assert (pose.x_m, pose.y_m, pose.yaw_rad) == pytest.approx((1.0, 1.22, math.pi / 2))


def test_readings_come_at_rate_hz() -> None:
    sensor = PoseSensor(PoseSensorSpec(rate_hz=20.0), (0.0, 0.0, 0.0), seed=0)
    stamps = set()
    for i in range(1, 101):  # 1 s of 100 Hz physics
        sensor.update((i * STEP_M, 0.0, 0.0), i * 0.01)
        stamps.add(sensor.reading.stamp_s)
    assert len(stamps) == 21  # t = 0 plus 20 per second
    gaps = sorted(stamps)
    assert all(b - a == pytest.approx(0.05) for a, b in itertools.pairwise(gaps))
