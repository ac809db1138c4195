"""Fixed-step clock: exact simulated time, headless speed, pacing to the wall clock."""

from __future__ import annotations

import time

import pytest

from sim.clock import SimClock


class FakeWall:
    """A wall clock the test moves by hand; ``sleep`` advances it exactly."""

    def __init__(self) -> None:
        self.now = 100.0
        self.slept = 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.slept += seconds
        self.now += seconds


def test_time_is_an_exact_step_count() -> None:
    clock = SimClock(0.01)
    for _ in range(100_000):
        clock.tick()
    assert clock.t_s == 1000.0


def test_headless_mode_never_sleeps_and_reports_sim_per_wall_seconds() -> None:
    wall = FakeWall()
    clock = SimClock(0.01, wall=wall, sleep=wall.sleep)
    for _ in range(100):
        clock.tick()
        wall.now += 0.001  # each step costs 1 ms of wall time
    assert wall.slept == 0.0
    assert clock.real_time_factor() == pytest.approx(10.0)


def test_paced_mode_sleeps_to_the_wall_clock() -> None:
    wall = FakeWall()
    clock = SimClock(0.01, paced=True, wall=wall, sleep=wall.sleep)
    for _ in range(50):
        clock.tick()
    assert wall.slept == pytest.approx(0.5)
    assert clock.real_time_factor() == pytest.approx(1.0)


def test_paced_at_double_speed() -> None:
    wall = FakeWall()
    clock = SimClock(0.01, paced=True, speed=2.0, wall=wall, sleep=wall.sleep)
    for _ in range(100):
        clock.tick()
    assert wall.slept == pytest.approx(0.5)
    assert clock.real_time_factor() == pytest.approx(2.0)


def test_falling_far_behind_reanchors_instead_of_bursting() -> None:
    wall = FakeWall()
    clock = SimClock(0.01, paced=True, max_lag_s=0.25, wall=wall, sleep=wall.sleep)
    clock.tick()
    wall.now += 2.0  # a two-second stall (debugger, slow frame)
    clock.tick()  # 2 s behind: re-anchor, no catch-up burst
    slept_before = wall.slept
    clock.tick()
    assert wall.slept - slept_before == pytest.approx(0.01)  # paced again from the stall


def test_paced_mode_keeps_real_time_on_the_real_wall_clock() -> None:
    clock = SimClock(0.01, paced=True)
    start = time.perf_counter()
    for _ in range(50):  # 0.5 s simulated
        clock.tick()
    elapsed = time.perf_counter() - start
    assert elapsed >= 0.45  # it slept: it never runs ahead of the wall clock
    assert clock.real_time_factor() <= 1.0 + 0.01 / elapsed


def test_bad_step_and_speed_are_refused() -> None:
    with pytest.raises(ValueError, match=r"dt_s: 0.5 s is outside"):
        SimClock(0.5)
    with pytest.raises(ValueError, match=r"speed: -1.0 must be positive"):
        SimClock(0.01, paced=True, speed=-1.0)
