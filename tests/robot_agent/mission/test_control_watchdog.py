"""The control-loop watchdog stops the wheels when the loop stops feeding it."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest
from mission_kit import STATION, corridor_map

from robot_agent.mission.watchdog import ControlWatchdog
from sim.hardware import SimHardware
from sim.world import World


class FakeClock:
    """The robot's time, moved by the test; ``reads`` counts the watchdog's looks at it."""

    def __init__(self) -> None:
        self.t = 0.0
        self.reads = 0

    def __call__(self) -> float:
        self.reads += 1
        return self.t


def wait_until(predicate: Callable[[], bool], what: str, timeout_s: float = 5.0) -> None:
    """Poll for the watchdog thread (a real thread) to get round to something."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.001)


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
    clock = FakeClock()
    dog = ControlWatchdog(hw, timeout_s=0.05, clock=clock)
    dog.start()
    try:
        for _ in range(10):  # a healthy loop: fed every 10 ms of the robot's time
            dog.feed()
            looked = clock.reads
            wait_until(lambda looked=looked: clock.reads > looked, "the thread to check")
            clock.t += 0.01
        assert dog.trips == 0
        clock.t += 0.2  # the loop hangs
        wait_until(lambda: dog.trips == 1, "the thread to trip")
        looked = clock.reads
        wait_until(lambda: clock.reads > looked + 1, "two more checks")
        assert dog.trips == 1  # one trip per stall
    finally:
        dog.close()
    world.run(0.5)
    assert world.truth.motion("r1").speed_mps < 1e-3


def test_timeout_must_be_positive() -> None:
    with pytest.raises(ValueError, match="timeout_s must be positive"):
        ControlWatchdog(SimHardware(moving_robot()[0], "r1"), timeout_s=0.0)


def test_the_agents_watchdog_runs_on_the_robots_clock_not_the_wall_clock() -> None:
    from robot_agent.agent import RobotAgent

    world, hw = moving_robot()
    agent = RobotAgent("r1", hw, world.hospital, world.spec,
                       dispatcher_url="http://127.0.0.1:9", token="t")  # fmt: skip
    dog = agent.watchdog
    dog.feed()
    dog.start()
    try:
        time.sleep(4 * dog.timeout_s)  # descheduled: wall time passes, the robot's does not
        assert dog.trips == 0 and world.truth.motion("r1").speed_mps > 0.4
        world.run(2 * dog.timeout_s)  # the robot's clock runs on without the loop
        wait_until(lambda: dog.trips == 1, "the thread to trip")
        world.run(0.5)
        assert world.truth.motion("r1").speed_mps < 1e-3
    finally:
        dog.close()
