"""A small hospital floor and helpers for the kinematic simulator's tests."""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from sim.hardware import SimHardware
from sim.world import World

CHARGER_XY = (4.0, 6.0)


def corridor_map() -> HospitalMap:
    """30 x 12 m floor, one straight red lane along y = 6 and a curved yellow one."""
    return HospitalMap.model_validate(
        {
            "format_version": 1,
            "name": "test corridor",
            "floor": {"size_m": [30.0, 12.0]},
            "lanes": [
                {"id": "red", "color": "red", "rgb": [200, 30, 30], "path": [[1, 6], [29, 6]]},
                {
                    "id": "yellow",
                    "color": "yellow",
                    "rgb": [230, 200, 20],
                    "path": [[1, 3], {"x": 15, "y": 3, "arc_radius_m": 2.0}, [15, 11]],
                },
            ],
            "stations": [
                {
                    "name": "charger 1",
                    "kind": "charger",
                    "lane": "red",
                    "pose": {"x": CHARGER_XY[0], "y": CHARGER_XY[1], "yaw_rad": 0.0},
                },
                {
                    "name": "ward",
                    "kind": "pickup",
                    "lane": "red",
                    "pose": {"x": 10.0, "y": 6.0, "yaw_rad": 0.0},
                },
            ],
        }
    )


def chair_pose_behind(
    robot: Pose2D,
    model_name: str,
    *,
    gap_m: float = 0.0,
    lateral_m: float = 0.0,
    yaw_rad: float = 0.0,
) -> Pose2D:
    """Pose of W for a chair facing the robot's rear, ``gap_m`` short of docked.

    Docked means W parallel to R with the robot centre at (l_v, 0) in W; the chair is
    then moved ``gap_m`` further back, ``lateral_m`` to the robot's left and yawed
    ``yaw_rad`` about its caster midpoint (so the casters' offset stays ``lateral_m``).
    """
    model = WHEELCHAIR_CATALOG[model_name]
    mid_x_r = model.caster_offset_m - model.l_v_m - gap_m  # caster midpoint in R
    r_T_w = Pose2D(
        mid_x_r - math.cos(yaw_rad) * model.caster_offset_m,
        lateral_m - math.sin(yaw_rad) * model.caster_offset_m,
        yaw_rad,
    )
    return robot.compose(r_T_w)


def drive(world: World, robot_id: str, twist: tuple[float, float, float], seconds: float) -> None:
    """Command the wheel speeds of a body twist and run."""
    hw = SimHardware(world, robot_id)
    m = world.robot(robot_id).body.kinematics.m
    hw.set_wheel_speeds(m @ np.array(twist))
    world.run(seconds)


def stop(world: World, robot_id: str, seconds: float = 0.5) -> None:
    drive(world, robot_id, (0.0, 0.0, 0.0), seconds)


def reverse_onto(
    world: World, robot_id: str, *, speed_mps: float = 0.1, max_s: float = 5.0
) -> bool:
    """Reverse until the stopper switch closes (True) or ``max_s`` passes (False)."""
    hw = SimHardware(world, robot_id)
    m = world.robot(robot_id).body.kinematics.m
    hw.set_wheel_speeds(m @ np.array([-speed_mps, 0.0, 0.0]))
    for _ in range(round(max_s / world.dt_s)):
        world.step()
        if hw.read_dock().stopper_closed:
            hw.set_wheel_speeds(np.zeros(4))
            world.run(0.3)
            return True
    hw.set_wheel_speeds(np.zeros(4))
    world.run(0.3)
    return False


def expand_until_loaded(world: World, robot_id: str, *, max_s: float = 5.0) -> None:
    """What the agent does: expand until the mean pad load passes the threshold, then hold."""
    hw = SimHardware(world, robot_id)
    threshold = world.spec.dock.load_threshold_n
    hw.command_expander("expand")
    for _ in range(round(max_s / world.dt_s)):
        world.step()
        dock = hw.read_dock()
        if (dock.left_load_n + dock.right_load_n) / 2.0 >= threshold or dock.expander_end_of_travel:
            break
    hw.command_expander("hold")
    world.step()


def docked_world(
    model_name: str = "standard-18", *, seed: int = 0, spec: RobotSpec | None = None
) -> tuple[World, str]:
    """A world with robot ``r1`` at (10, 6) coupled to a chair it reversed onto."""
    world = World(corridor_map(), seed=seed, spec=spec)
    pose = Pose2D(10.0, 6.0, 0.0)
    world.add_robot("r1", pose)
    chair = world.place_wheelchair(model_name, chair_pose_behind(pose, model_name, gap_m=0.10))
    assert reverse_onto(world, "r1"), "stopper never closed"
    expand_until_loaded(world, "r1")
    assert world.truth.towed_chair("r1") == chair, world.events
    return world, chair
