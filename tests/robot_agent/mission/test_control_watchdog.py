"""The control-loop watchdog stops the wheels when the loop stops feeding it."""

from __future__ import annotations

import time

import numpy as np
import pytest
from mission_kit import STATION, corridor_map

from robot_agent.mission.watchdog import ControlWatchdog
from sim.hardware import SimHardware
from sim.world import World


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def moving_robot() -> tuple[World, SimHardware]:
    world = World(corridor_map())
    world.add_robot("r1", STATION)
    hw = SimHardware(world, "r1")
    m = world.robot("r1").body.kinematics.m
    hw.set_wheel_speeds(m @ np.array([0.5, 0.0, 0.0]))
    world.run(1.0)
    return world, hw


def test_a_stalled_loop_trips_once_and_zeroes_the_wheels() -> None:
    world, hw = moving_robot()
    clock = FakeClock()
    dog = ControlWatchdog(hw, timeout_s=0.3, clock=clock)
    clock.t = 0.2
    assert not dog.check()  # fed recently enough
    clock.t = 0.31
    assert dog.check() and dog.trips == 1
    assert not dog.check()  # one trip per stall
    world.run(0.5)
    assert world.truth.motion("r1").speed_mps < 1e-3
    assert dog.take_trip() and not dog.take_trip()
    dog.feed()
    assert dog.longest_stall_s == pytest.approx(0.31)


def test_the_watchdog_thread_stops_a_robot_whose_loop_hangs() -> None:
    world, hw = moving_robot()
    dog = ControlWatchdog(hw, timeout_s=0.05)
    dog.start()
    try:
        for _ in range(10):  # a healthy loop: fed every 10 ms of wall time
            dog.feed()
            time.sleep(0.01)
        assert dog.trips == 0
        time.sleep(0.2)  # the loop hangs
        assert dog.trips == 1
    finally:
        dog.close()
    world.run(0.5)
    assert world.truth.motion("r1").speed_mps < 1e-3


def test_timeout_must_be_positive() -> None:
    with pytest.raises(ValueError, match="timeout_s must be positive"):
        ControlWatchdog(SimHardware(moving_robot()[0], "r1"), timeout_s=0.0)
