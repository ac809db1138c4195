"""Shared helpers of the mission tests: a corridor floor, a chair at its station, a loop."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.hardware import Hardware
from robot_agent.mission.context import motion_context
from robot_agent.mission.docking import DockingSequence
from robot_agent.mission.settings import MissionSettings
from robot_agent.settings import AgentSettings
from sim.hardware import SimHardware
from sim.world import World

STATION = Pose2D(10.0, 6.0, 0.0)  # the docking pose of "ward" on the corridor map
CONTROL_DT_S = 0.02


def corridor_map() -> HospitalMap:
    """30 x 12 m floor with one straight red lane along y = 6 and a station on it."""
    return HospitalMap.model_validate(
        {
            "format_version": 1,
            "name": "mission corridor",
            "floor": {"size_m": [30.0, 12.0]},
            "lanes": [{"id": "red", "color": "red", "rgb": [200, 30, 30], "path": [[1, 6], [29, 6]]}],
            "stations": [
                {"name": "ward", "kind": "pickup", "lane": "red",
                 "pose": {"x": STATION.x_m, "y": STATION.y_m, "yaw_rad": 0.0}},
            ],
        }
    )  # fmt: skip


def chair_pose(
    station: Pose2D,
    model: str,
    *,
    lateral_m: float = 0.0,
    yaw_rad: float = 0.0,
    back_m: float = 0.0,
) -> Pose2D:
    """W of a chair waiting at ``station``: docked pose, moved left/back, yawed about the casters."""
    m = WHEELCHAIR_CATALOG[model]
    mid_x = m.caster_offset_m - m.l_v_m - back_m  # caster midpoint in the station frame
    return station.compose(
        Pose2D(
            mid_x - math.cos(yaw_rad) * m.caster_offset_m,
            lateral_m - math.sin(yaw_rad) * m.caster_offset_m,
            yaw_rad,
        )
    )


def raw_robot_pose(hw: Hardware, world: World) -> Pose2D:
    """The robot's pose from the T265 reading alone (G_T_C2 * C2_T_R)."""
    return hw.read_pose().g_T_c2.compose(world.spec.pose_sensor.robot_T_c2().inverse())


def control_loop(
    world: World, step: Callable[[float], bool], *, max_s: float, dt_s: float = CONTROL_DT_S
) -> None:
    """Call ``step(dt)`` every control period, stepping the world between; until it returns True."""
    per_tick = round(dt_s / world.dt_s)
    while world.t_s < max_s:
        if step(dt_s):
            return
        for _ in range(per_tick):
            world.step()
    raise AssertionError(f"not done after {max_s} s of simulated time")


def docking_at_station(
    model: str | None = "standard-18",
    *,
    lateral_m: float = 0.0,
    yaw_rad: float = 0.0,
    brakes_on: bool = False,
    order_model: str | None = None,
    seed: int = 0,
    settings: MissionSettings | None = None,
) -> tuple[World, SimHardware, DockingSequence]:
    """A robot 2 m ahead of the station facing the chair waiting there (``model`` None:
    no chair), and its docking sequence, not started."""
    world = World(corridor_map(), seed=seed)
    world.add_robot("r1", STATION.compose(Pose2D(2.0, 0.0, math.pi)))
    if model is not None:
        pose = chair_pose(STATION, model, lateral_m=lateral_m, yaw_rad=yaw_rad)
        world.place_wheelchair(model, pose, brakes_on=brakes_on)
    hw = SimHardware(world, "r1")
    context = motion_context(hw, world.spec, settings=settings)
    return world, hw, DockingSequence(context, STATION, wheelchair_model=order_model)


def run_docking(
    world: World,
    hw: SimHardware,
    sequence: DockingSequence,
    *,
    until: Callable[[object], bool] | None = None,
    max_s: float = 400.0,
) -> object:
    """Step the docking on the T265's pose until it is done, or ``until(outcome)``; the
    last outcome (None if it ended on ``done``)."""
    last: list[object] = [None]

    def step(dt_s: float) -> bool:
        outcome = sequence.step(raw_robot_pose(hw, world), dt_s)
        if outcome is not None:
            last[0] = outcome
        return sequence.done or (until is not None and until(outcome))

    control_loop(world, step, max_s=world.t_s + max_s)
    return last[0]


def dock_at_station(
    model: str = "standard-18",
    *,
    lateral_m: float = 0.0,
    yaw_rad: float = 0.0,
    brakes_on: bool = False,
    order_model: str | None = None,
    seed: int = 0,
    settings: MissionSettings | None = None,
) -> tuple[World, SimHardware, DockingSequence]:
    """``docking_at_station``, run to the end."""
    world, hw, sequence = docking_at_station(
        model,
        lateral_m=lateral_m,
        yaw_rad=yaw_rad,
        brakes_on=brakes_on,
        order_model=order_model,
        seed=seed,
        settings=settings,
    )
    run_docking(world, hw, sequence)
    return world, hw, sequence


def drive_polyline(
    world: World,
    robot_id: str,
    path_xy: np.ndarray,
    *,
    speed_mps: float = 0.8,
    on_tick: Callable[[], None] | None = None,
    dt_s: float = CONTROL_DT_S,
) -> None:
    """Test-only ideal driver: pure pursuit on the TRUE pose along ``path_xy``, facing
    along the path (so the camera looks ahead), until the end is within 5 cm."""
    hw = SimHardware(world, robot_id)
    m = world.robot(robot_id).body.kinematics.m
    lookahead_m = 0.4
    end = path_xy[-1]

    def step(dt: float) -> bool:
        pose = world.truth.robot_pose(robot_id)
        p = np.array([pose.x_m, pose.y_m])
        if np.linalg.norm(end - p) < 0.05:
            hw.set_wheel_speeds(np.zeros(4))
            return True
        i = int(np.argmin(np.linalg.norm(path_xy - p, axis=1)))
        ahead = path_xy[i:]
        far = np.nonzero(np.linalg.norm(ahead - p, axis=1) >= lookahead_m)[0]
        goal = ahead[far[0]] if len(far) else end
        direction = (goal - p) / max(float(np.linalg.norm(goal - p)), 1e-9)
        speed = min(speed_mps, 1.5 * float(np.linalg.norm(end - p)) + 0.05)
        heading = math.atan2(direction[1], direction[0])
        wz = 2.0 * math.atan2(math.sin(heading - pose.yaw_rad), math.cos(heading - pose.yaw_rad))
        c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
        v = direction * speed
        hw.set_wheel_speeds(m @ np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1], wz]))
        if on_tick is not None:
            on_tick()
        return False

    control_loop(
        world, step, max_s=world.t_s + 10.0 * len(path_xy) * 0.01 / speed_mps + 60.0, dt_s=dt_s
    )


def without_tags(hospital: HospitalMap, ids: set[int]) -> HospitalMap:
    """The same floor with some tags gone (peeled off, or too dirty to decode)."""
    return hospital.model_copy(
        update={"fiducials": [f for f in hospital.fiducials if f.id not in ids]}
    )


def ride_corridor_map() -> HospitalMap:
    """A straight red lane along y = 6: a depot at x = 3, a pickup at x = 10 and an
    x-ray room at x = 5, both facing west (the robot tows westward)."""
    return HospitalMap.model_validate(
        {
            "format_version": 1,
            "name": "ride corridor",
            "floor": {"size_m": [24.0, 12.0]},
            "lanes": [{"id": "red", "color": "red", "rgb": [200, 30, 40], "path": [[1, 6], [23, 6]]}],
            "stations": [
                {"name": "depot", "kind": "depot", "lane": "red",
                 "pose": {"x": 3.0, "y": 6.0, "yaw_rad": 0.0}},
                {"name": "ward", "kind": "pickup", "lane": "red",
                 "pose": {"x": 10.0, "y": 6.0, "yaw_rad": math.pi}},
                {"name": "xray", "kind": "destination", "lane": "red",
                 "pose": {"x": 5.0, "y": 6.0, "yaw_rad": math.pi}},
            ],
            "fiducials": [
                {"id": 1, "x": 9.1, "y": 6.27, "yaw_rad": math.pi},
                {"id": 2, "x": 4.1, "y": 6.27, "yaw_rad": math.pi},
            ],
        }
    )  # fmt: skip


class CorridorRide:
    """The ride corridor with one robot at the depot, an executor and a waiting chair."""

    def __init__(
        self,
        *,
        seed: int = 1,
        model: str = "standard-18",
        hospital: HospitalMap | None = None,
        floor: HospitalMap | None = None,
        protective_field: bool = True,
    ) -> None:
        """``hospital``: the agent's map if not ``ride_corridor_map``; ``floor``: the
        simulated floor if not that map (a tag peeled off the floor, still on the map);
        ``protective_field``: the agent stops for what its depth camera sees."""
        from harness.rides.chairs import RideWorld
        from robot_agent.mission.context import mission_context
        from robot_agent.mission.executor import MissionExecutor
        from routing import plan_route
        from routing.orders import ride_order

        self.hospital = hospital or ride_corridor_map()
        self.world = World(floor or self.hospital, seed=seed, camera_hz=15.0)
        self.world.add_robot("r1", Pose2D(3.0, 6.0, 0.0))
        self.hw = SimHardware(self.world, "r1")
        agent = AgentSettings(control_rate_hz=50.0, camera_rate_hz=30.0)
        mission = MissionSettings(protective_field=protective_field)
        context = mission_context(
            self.hw, self.hospital, self.world.spec, agent=agent, settings=mission
        )
        self.executor = MissionExecutor(context)
        h = self.hospital
        self.order = ride_order(
            f"ride-{seed}",
            hospital=h,
            to_pickup=plan_route(h, "depot", "ward", mode="any"),
            pickup="ward",
            towing=plan_route(h, "ward", "xray", mode="towing"),
            destination="xray",
            wheelchair_model=model,
        )
        self.rides = RideWorld(self.world, seed=seed)
        self.placement = self.rides.on_order(self.order)
        self.executor.accept_order(self.order)

    def run_until(self, done: Callable[[], bool], *, max_s: float) -> None:
        def step(dt: float) -> bool:
            self.executor.tick()
            return done()

        control_loop(self.world, step, max_s=self.world.t_s + max_s)

    def kinds(self) -> list[str]:
        return [e.kind for e in self.executor.events]
