"""A simulated floor for live agents: robots on one ``World``, chairs at their pickups.

Agents built on ``robot_agent.agent.RobotAgent`` take ``SimFloor`` as their
``Stepper``: each ``advance`` steps the shared world and paces it to ``speed``
times real time (0: as fast as the CPU allows), yielding to the event loop so
the agent links keep talking. When a robot receives a ride order its chair is
placed at the pickup (``RideWorld``); when it reports the chair undocked,
staff wheel the patient away.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

from harness.fleet.floor_publisher import FloorPublisher
from harness.fleet.floor_snapshot import floor_snapshot
from harness.rides.chairs import RideWorld
from protocol.agent_link import Order
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from robot_agent.agent import RobotAgent
from robot_agent.mission.events import MissionEvent
from sim.hardware import SimHardware
from sim.lighting import LightingPreset
from sim.world import World

PUBLISH_EVERY_S = 0.2  # [s] of simulated time between two published floors (if published)


class SimFloor:
    """One world, any number of robots, paced to ``speed`` x real time."""

    def __init__(
        self,
        hospital: HospitalMap,
        *,
        seed: int = 0,
        lighting: LightingPreset = "nominal",
        camera_hz: float = 15.0,
        speed: float = 1.0,
        chair_outliers: bool = True,
        people: int = 0,
        obstacles: int = 0,
    ) -> None:
        """``people`` walk the floor and ``obstacles`` beds and carts are parked on its
        tapes for minutes (scenario-seeded by ``seed``: ``sim.people``, ``sim.parked``)."""
        if speed < 0:
            raise ValueError(f"speed: {speed} must be >= 0 (0: as fast as possible)")
        self.world = World(hospital, seed=seed, lighting=lighting, camera_hz=camera_hz)
        self.world.bodies.populate(people=people, obstacles=obstacles, seed=seed)
        self.rides = RideWorld(self.world, seed=seed, outliers=chair_outliers)
        self.speed = speed
        self._carrying: dict[str, str] = {}  # robot id -> chair id of its ride
        self._orders_seen: set[str] = set()
        self.blocked_by: dict[str, int] = {}  # blocked reports by what truly stood ahead
        self._wall0: float | None = None
        self._sim0 = 0.0
        self.steps = 0
        self.publisher: FloorPublisher | None = None
        self._published_s = -PUBLISH_EVERY_S

    def publish_floor(self, *, host: str = "127.0.0.1", port: int = 0) -> str:
        """Serve this floor's people and parked objects (``harness.fleet.floor_publisher``)
        while it runs; returns the URL a dashboard reads (``--floor-feed``)."""
        if self.publisher is None:
            self.publisher = FloorPublisher(host, port)
            self.publisher.publish(floor_snapshot(self.world))
        return self.publisher.url

    def add_robot(self, robot_id: str, station: str) -> SimHardware:
        """A robot waking up at ``station``."""
        return self.place_robot(robot_id, self.world.hospital.station(station).pose.pose())

    def place_robot(self, robot_id: str, pose: Pose2D) -> SimHardware:
        """A robot waking up at ``pose`` (in G)."""
        self.world.add_robot(robot_id, pose)
        hw = SimHardware(self.world, robot_id)
        self.world.robot(robot_id).camera.renderer()  # build the floor raster before timing
        return hw

    def order_hook(self, robot_id: str) -> Callable[[Order], None]:
        def on_order(order: Order) -> None:
            # a dispatcher re-sends the order it believes current after a reconnect: the
            # chair for it already waits (or sits on the robot's deck)
            if order.order_id in self._orders_seen:
                return
            self._orders_seen.add(order.order_id)
            placement = self.rides.on_order(order)
            if placement is not None:
                self._carrying[robot_id] = placement.chair_id
                self.world.assign_chair(placement.chair_id, robot_id)

        return on_order

    def event_hook(self, robot_id: str) -> Callable[[MissionEvent], None]:
        def on_event(event: MissionEvent) -> None:
            if event.kind == "blocked":
                body = self.world.nearest_ahead(robot_id)
                what: str = "nothing" if body is None else body.kind
                if body is not None and body.kind == "chair":
                    what = "waiting chair" if body.speed_mps == 0.0 else "towed chair"
                self.blocked_by[what] = self.blocked_by.get(what, 0) + 1
            if event.kind == "undocked" and robot_id in self._carrying:
                self.rides.wheel_away(self._carrying.pop(robot_id))
            # cancelled before pickup (a robot making way for traffic): the ride goes back
            # to the queue, and the robot that takes it next, perhaps on another shard, has
            # its chair placed; this one is taken away (not one on a deck)
            carried = self._carrying.get(robot_id)
            if event.kind == "cancelled" and carried and self.rides.wheel_away(carried):
                del self._carrying[robot_id]

        return on_event

    def chair_of(self, robot_id: str) -> str | None:
        """The chair of the robot's current ride (waiting for it or on its deck)."""
        return self._carrying.get(robot_id)

    def attach(self, agent: RobotAgent) -> None:
        """Wire an agent's order and event listeners to this floor."""
        agent.order_listeners.append(self.order_hook(agent.robot_id))
        agent.event_listeners.append(self.event_hook(agent.robot_id))

    async def advance(self, dt_s: float) -> None:
        """Step the world by ``dt_s`` and wait until the pace allows the next step."""
        if self._wall0 is None:
            self._wall0, self._sim0 = time.monotonic(), self.world.t_s
        for _ in range(max(1, round(dt_s / self.world.dt_s))):
            self.world.step()
            self.steps += 1
        self.world.drain_events()
        if self.publisher is not None and self.world.t_s - self._published_s >= PUBLISH_EVERY_S:
            self.publisher.publish(floor_snapshot(self.world))
            self._published_s = self.world.t_s
        if self.speed <= 0:
            await asyncio.sleep(0)
            return
        due = self._wall0 + (self.world.t_s - self._sim0) / self.speed
        await asyncio.sleep(max(0.0, due - time.monotonic()))

    def real_time_factor(self) -> float:
        if self._wall0 is None:
            return 0.0
        return (self.world.t_s - self._sim0) / max(time.monotonic() - self._wall0, 1e-9)
