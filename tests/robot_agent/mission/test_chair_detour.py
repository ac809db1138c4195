"""A pickup reached from behind its waiting chair: the robot goes round it, then docks.

The map is built here: one straight red lane along y = 6, the robot's depot at
x = 6, the pickup at x = 12 facing east (its chair stands west of it, on the
lane the robot comes along) and the destination at x = 17, also facing east.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from mission_kit import control_loop

from harness.rides.chairs import RideWorld
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.mission.context import mission_context
from robot_agent.mission.detour import approaches_from_behind, chair_clearances
from robot_agent.mission.docking import DockingSequence
from robot_agent.mission.executor import MissionExecutor
from robot_agent.mission.states import MissionState
from robot_agent.settings import AgentSettings
from routing import plan_route
from routing.orders import ride_order
from sim.hardware import SimHardware
from sim.world import World

MODEL = "standard-18"


def behind_map() -> HospitalMap:
    return HospitalMap.model_validate(
        {
            "format_version": 1,
            "name": "pickup from behind",
            "floor": {"size_m": [30.0, 12.0]},
            "lanes": [{"id": "red", "color": "red", "rgb": [200, 30, 40], "path": [[1, 6], [29, 6]]}],
            "stations": [
                {"name": "depot", "kind": "depot", "lane": "red", "pose": {"x": 6.0, "y": 6.0, "yaw_rad": 0.0}},
                {"name": "ward", "kind": "pickup", "lane": "red", "pose": {"x": 12.0, "y": 6.0, "yaw_rad": 0.0}},
                {"name": "xray", "kind": "destination", "lane": "red",
                 "pose": {"x": 17.0, "y": 6.0, "yaw_rad": 0.0}},
            ],
            "fiducials": [
                {"id": 1, "x": 9.0, "y": 6.27}, {"id": 2, "x": 13.4, "y": 6.27},
                {"id": 3, "x": 17.9, "y": 6.27},
            ],
        }
    )  # fmt: skip


def inside_chair(robot: Pose2D, chair: Pose2D) -> bool:
    """Does any point of the robot's body lie within the chair's footprint?"""
    m = WHEELCHAIR_CATALOG[MODEL]
    half_l, half_w = 0.28, 0.23
    grid = np.array([(x, y) for x in np.linspace(-half_l, half_l, 7)
                     for y in np.linspace(-half_w, half_w, 5)])  # fmt: skip
    in_chair = chair.inverse().compose(robot).apply(grid)
    x, y = in_chair[:, 0], in_chair[:, 1]
    box = (x > -m.main_wheel_radius_m) & (x < m.caster_offset_m + m.caster_radius_m)
    return bool(np.any(box & (np.abs(y) < m.main_wheel_track_m / 2 + 0.04)))


@pytest.mark.slow
def test_a_pickup_reached_from_behind_the_chair_is_docked_without_driving_over_it() -> None:
    hospital = behind_map()
    world = World(hospital, seed=4, camera_hz=15.0)
    world.add_robot("r1", Pose2D(6.0, 6.0, 0.0))
    hw = SimHardware(world, "r1")
    agent = AgentSettings(control_rate_hz=50.0, camera_rate_hz=30.0)
    executor = MissionExecutor(mission_context(hw, hospital, world.spec, agent=agent))
    order = ride_order("ride-behind", hospital=hospital,
                       to_pickup=plan_route(hospital, "depot", "ward", mode="any"), pickup="ward",
                       towing=plan_route(hospital, "ward", "xray", mode="towing"),
                       destination="xray", wheelchair_model=MODEL)  # fmt: skip
    assert approaches_from_behind(order, 1)
    placement = RideWorld(world, seed=4, outliers=False).on_order(order)
    assert placement is not None, "the ride order has no dock action, so no chair was placed"
    chair0 = world.truth.chair_pose(placement.chair_id)
    executor.accept_order(order)
    overlaps, side = 0, 0.0

    def step(dt: float) -> bool:
        nonlocal overlaps, side
        executor.tick()
        if not isinstance(executor.activities.current, DockingSequence) and executor.chair is None:
            pose = world.truth.robot_pose("r1")
            overlaps += inside_chair(pose, world.truth.chair_pose(placement.chair_id))
            side = max(side, abs(pose.y_m - 6.0))
        return executor.state in (MissionState.FINISHED, MissionState.FAILED)

    control_loop(world, step, max_s=300.0)
    kinds = [e.kind for e in executor.events]
    assert kinds == ["arrived", "docked", "arrived", "undocked", "completed"], executor.events
    assert overlaps == 0
    _, side_m = chair_clearances(world.spec, WHEELCHAIR_CATALOG[MODEL])
    assert side > side_m - 0.1  # it went round the chair, beside it (drift aside)
    # the chair never moved before the grip and was towed to the destination
    chair = world.truth.chair_pose(placement.chair_id)
    assert abs(chair.x_m - (17.0 - WHEELCHAIR_CATALOG[MODEL].l_v_m)) < 0.05, chair
    assert abs(chair0.y_m - 6.0) < 0.05 and abs(chair.y_m - 6.0) < 0.05


def test_a_pickup_reached_facing_the_chair_needs_no_detour() -> None:
    hospital = behind_map()
    # the pickup faces west, and so does the depot the chair is towed to (arriving westward)
    flipped = hospital.model_copy(
        update={
            "stations": [
                s.model_copy(update={"pose": s.pose.model_copy(update={"yaw_rad": math.pi})})
                if s.name in ("ward", "depot")
                else s
                for s in hospital.stations
            ]
        }
    )
    order = ride_order("ride-front", hospital=flipped,
                       to_pickup=plan_route(flipped, "depot", "ward", mode="any"), pickup="ward",
                       towing=plan_route(flipped, "ward", "depot", mode="towing"),
                       destination="depot")  # fmt: skip
    assert not approaches_from_behind(order, 1)
