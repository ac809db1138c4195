"""The robot agent process: the agent link, the mission executor and the hardware, together.

``RobotAgent`` is the ``LinkHandler`` of an ``AgentLinkClient``: orders and
instant actions from the dispatcher go to the executor; every control tick the
executor's events are queued and sent in order as numbered link events, which
the client buffers through a lost link and replays on reconnect, while the
executor keeps driving its order. State goes out at the client's rate.

The control loop advances by a ``Stepper``: ``RealTimeStepper`` sleeps one
control period (a real robot's hardware runs on its own); a simulator passes
one that steps its world instead (``harness.fleet.sim_floor``). The watchdog
thread stops the wheels if this loop ever stops ticking while the robot's clock
(``Hardware.now_s``) runs on.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable, Sequence
from typing import Protocol

from protocol.agent_link import (
    ErrorEntry,
    InstantAction,
    Order,
    OrderProgress,
    Point,
    Pose,
    State,
)
from protocol.hospital_map import HospitalMap
from protocol.robot import RobotSpec
from robot_agent.hardware import Hardware
from robot_agent.link_client import AgentLinkClient, LinkClientSettings
from robot_agent.mission.context import mission_context
from robot_agent.mission.events import MissionEvent
from robot_agent.mission.executor import MissionExecutor
from robot_agent.mission.settings import MissionSettings
from robot_agent.mission.watchdog import ControlWatchdog
from robot_agent.settings import AgentSettings
from robot_agent.telemetry import build_telemetry
from robot_agent.transport import AgentTransport, TransportFactory

log = logging.getLogger("towfleet.agent")
TELEMETRY_PERIOD_S = 1.0  # [s] dashboard extras (waypoints, thumbnails) at about 1 Hz
OrderListener = Callable[[Order], None]
EventListener = Callable[[MissionEvent], None]


class Stepper(Protocol):
    async def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` of robot time pass (sleep, or step a simulated world)."""
        ...


class RealTimeStepper:
    async def advance(self, dt_s: float) -> None:
        await asyncio.sleep(dt_s)


def _clamp(value: float, lo: float, hi: float) -> float:
    return min(max(value, lo), hi)


class RobotAgent:
    """One robot's agent: ``await agent.run(stepper)`` until ``stop()``."""

    def __init__(
        self,
        robot_id: str,
        hardware: Hardware,
        hospital: HospitalMap,
        robot: RobotSpec,
        *,
        dispatcher_url: str | Sequence[str],
        token: str,
        agent: AgentSettings | None = None,
        settings: MissionSettings | None = None,
        link: LinkClientSettings | None = None,
        watchdog_timeout_s: float | None = None,
        transport: TransportFactory | None = None,
    ) -> None:
        self.robot_id = robot_id
        self.hardware = hardware
        self.settings = settings or MissionSettings()
        timeout = watchdog_timeout_s or self.settings.watchdog_timeout_s
        # On the robot's own clock: a real robot's runs on without the loop; a simulated
        # one stands still while its process is descheduled, so CPU load never trips it.
        self.watchdog = ControlWatchdog(hardware, timeout_s=timeout, clock=hardware.now_s)
        context = mission_context(hardware, hospital, robot, agent=agent, settings=self.settings)
        self.executor = MissionExecutor(context, watchdog=self.watchdog)
        # The WebSocket agent link unless another transport is given (VDA 5050 over MQTT).
        self.client: AgentTransport = (
            transport(self)
            if transport is not None
            else AgentLinkClient(dispatcher_url, robot_id, token, self, settings=link)
        )
        self.order_listeners: list[OrderListener] = []
        self.event_listeners: list[EventListener] = []
        self.ticks = 0
        self._outbox: asyncio.Queue[MissionEvent] = asyncio.Queue()
        self._running = True
        self._link: asyncio.Task[None] | None = None
        self._sender: asyncio.Task[None] | None = None
        self._telemetry: asyncio.Task[None] | None = None

    # --- LinkHandler ------------------------------------------------------------------

    def current_state(self) -> State:
        ex = self.executor
        status = ex.status()
        progress = ex.progress()
        battery = self.hardware.read_battery()
        return State(
            robot_id=self.robot_id,
            order_id=progress.order_id if progress else None,
            order_update_id=progress.order_update_id if progress else None,
            order_status=progress.status if progress else None,
            last_node_id=progress.last_node_id if progress else None,
            last_node_index=progress.last_node_index if progress else None,
            edge_distance_done_m=progress.edge_distance_done_m if progress else 0.0,
            pose=Pose(x_m=status.pose.x_m, y_m=status.pose.y_m, yaw_rad=status.pose.yaw_rad),
            mode=status.mode,
            battery_soc=_clamp(battery.state_of_charge, 0.0, 1.0),
            charging=battery.charging,
            speed_mps=_clamp(status.speed_mps, 0.0, 5.0),
            cross_track_m=_clamp(status.cross_track_m, -10.0, 10.0),
            errors=[
                ErrorEntry(code=e.code, level=e.level, message=e.message[:500])
                for e in status.errors[:16]
            ],
            paused=status.paused,
            estopped=status.estopped,
            driving=status.driving,
        )

    def current_progress(self) -> OrderProgress | None:
        return self.executor.progress()

    async def on_order(self, order: Order) -> None:
        for listener in self.order_listeners:
            listener(order)
        refused = self.executor.accept_order(order)
        if refused:
            log.warning("robot %s: %s", self.robot_id, refused)

    async def on_instant_action(self, action: InstantAction) -> None:
        self.executor.instant_action(action.action_type, order_id=action.order_id)

    # --- the loop ---------------------------------------------------------------------

    def tick(self) -> None:
        """One control period: the executor, then its events to the outbox."""
        self.step()
        self.flush_events()

    def step(self) -> None:
        """The executor's control tick alone. It touches no asyncio object, so a fleet
        harness may run several agents' steps in worker threads (their OpenCV work
        releases the GIL) while the event loop waits; ``flush_events`` then runs on
        the loop's thread."""
        self.executor.tick()
        self.ticks += 1

    def flush_events(self) -> None:
        """The executor's new events to the listeners and the link's outbox (loop thread)."""
        for event in self.executor.drain_events():
            for listener in self.event_listeners:
                listener(event)
            self._outbox.put_nowait(event)

    def start_link(self) -> None:
        """Start the link client, the event sender and the watchdog (an external loop ticks)."""
        self.watchdog.start()
        self._link = asyncio.create_task(self.client.run(), name=f"link-{self.robot_id}")
        self._sender = asyncio.create_task(self._send_events(), name=f"events-{self.robot_id}")
        self._telemetry = asyncio.create_task(
            self._send_telemetry(), name=f"telemetry-{self.robot_id}"
        )

    def check_link(self) -> None:
        """Raise the link's fatal error (a bad token, a wrong robot) if it ended with one."""
        if self._link is not None and self._link.done():
            self._link.result()

    async def close(self) -> None:
        """Say goodbye on the link and stop its tasks and the watchdog."""
        self.watchdog.close()
        if self._sender is not None:
            self._sender.cancel()
        if self._telemetry is not None:
            self._telemetry.cancel()
        await self.client.close()
        if self._link is not None:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._link

    async def run(self, stepper: Stepper) -> None:
        """Link, event sender and control loop until ``stop()``."""
        self.start_link()
        dt = self.executor.context.agent.control_dt_s
        try:
            while self._running:
                self.tick()
                await stepper.advance(dt)
                self.check_link()
        finally:
            await self.close()

    def stop(self) -> None:
        self._running = False

    async def _send_telemetry(self) -> None:
        """Best effort, about once a second while the link is up (never buffered)."""
        while True:
            await asyncio.sleep(TELEMETRY_PERIOD_S)
            if not self.client.connected:
                continue
            run = self.executor.activities.run
            follower = run.follower if run is not None else None
            try:
                g_T_o = self.executor.context.localization.g_T_o
                telemetry = build_telemetry(self.robot_id, follower, g_T_o=g_T_o)
            except ValueError as exc:  # a thumbnail the protocol refuses: skip this one
                log.debug("robot %s: telemetry skipped: %s", self.robot_id, exc)
                continue
            await self.client.send_telemetry(telemetry)

    async def _send_events(self) -> None:
        """One consumer: events are numbered and sent in the order they happened."""
        while True:
            event = await self._outbox.get()
            pose = event.pose
            await self.client.send_event(
                event.kind,
                order_id=event.order_id,
                node_id=event.node_id,
                station=event.station,
                reason=event.reason[:500] if event.reason else None,
                pose=Pose(x_m=pose.x_m, y_m=pose.y_m, yaw_rad=pose.yaw_rad) if pose else None,
                tag_id=event.tag_id,
                obstacle=event.obstacle,
                blocked_for_s=event.blocked_for_s,
                obstacle_at=_point(event.obstacle_at),
            )


def _point(xy: tuple[float, float] | None) -> Point | None:
    return None if xy is None else Point(x_m=xy[0], y_m=xy[1])
