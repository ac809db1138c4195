"""Battery: drain by distance (more when towing) and time, charging at a charger."""

from __future__ import annotations

import numpy as np
import pytest
from kinematic_world import CHARGER_XY, corridor_map, docked_world, drive, stop

from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from sim.battery import Battery, BatteryDepleted
from sim.hardware import SimHardware
from sim.towing import towing_allocation
from sim.world import World, WorldError


def test_idle_drain_is_the_idle_power() -> None:
    battery = Battery(RobotSpec(), state_of_charge=1.0)
    for _ in range(3600):
        battery.step(1.0, rolled_m=0.0, towing=False, on_charger=False)
    assert battery.energy_wh == pytest.approx(240.0 - 15.0)


def energy_per_metre(world: World, seconds: float, twist: tuple[float, float, float]) -> float:
    """Wh per metre of wheel travel over a drive, the idle share taken out."""
    robot = world.robot("r1")
    e0, m0 = robot.battery.energy_wh, robot.body.wheel_travel_m
    drive(world, "r1", twist, seconds)
    idle_wh = world.spec.battery_idle_w * seconds / 3600.0
    return (e0 - robot.battery.energy_wh - idle_wh) / (robot.body.wheel_travel_m - m0)


def test_towing_drains_more_per_metre_than_driving_alone() -> None:
    spec = RobotSpec()
    alone = World(corridor_map())
    alone.add_robot("r1", Pose2D(10.0, 6.0, 0.0))
    assert energy_per_metre(alone, 10.0, (0.5, 0.0, 0.0)) == pytest.approx(spec.battery_wh_per_m)
    towing, _ = docked_world()
    twist = towing_allocation(WHEELCHAIR_CATALOG["standard-18"].l_v_m) @ np.array([0.5, 0.0])
    per_m = energy_per_metre(towing, 10.0, (twist[0], twist[1], twist[2]))
    assert per_m == pytest.approx(spec.battery_wh_per_m_towing)
    assert towing.truth.towed_chair("r1") is not None


def test_charging_when_parked_at_a_charger_only() -> None:
    world = World(corridor_map())
    world.add_robot("on", Pose2D(CHARGER_XY[0] + 0.05, CHARGER_XY[1], 0.0), state_of_charge=0.5)
    world.add_robot(
        "near", Pose2D(CHARGER_XY[0] + 0.2, CHARGER_XY[1] + 1.0, 0.0), state_of_charge=0.5
    )
    world.run(60.0)
    on, near = SimHardware(world, "on").read_battery(), SimHardware(world, "near").read_battery()
    gain = (300.0 - 15.0) * 60.0 / 3600.0 / 240.0
    assert on.charging and on.state_of_charge == pytest.approx(0.5 + gain, abs=1e-6)
    assert not near.charging and near.state_of_charge == pytest.approx(0.5 - 0.25 / 240.0)


def test_empty_battery_cuts_the_drive() -> None:
    world = World(corridor_map())
    world.add_robot("r1", Pose2D(10.0, 6.0, 0.0), state_of_charge=0.5 / 240.0)  # 0.5 Wh left
    drive(world, "r1", (1.0, 0.0, 0.0), 5.0)
    depleted = [e for e in world.events if isinstance(e, BatteryDepleted)]
    assert len(depleted) == 1 and "drive cut" in depleted[0].reason
    x_stopped = world.truth.robot_pose("r1").x_m
    assert x_stopped < 10.0 + 1.5  # 0.5 Wh at 0.5 Wh/m is about one metre
    stop(world, "r1", 1.0)
    assert world.truth.robot_pose("r1").x_m == pytest.approx(x_stopped, abs=0.05)
    assert SimHardware(world, "r1").read_battery().state_of_charge == 0.0


def test_bad_state_of_charge_is_refused_naming_the_field() -> None:
    world = World(corridor_map())
    with pytest.raises(WorldError, match=r"robot 'r1': state_of_charge: 1.5 is outside 0..1"):
        world.add_robot("r1", Pose2D(10.0, 6.0, 0.0), state_of_charge=1.5)
