"""The dispatcher's side of the agent link: implements ``server.link.listener.AgentListener``.

Reports become live telemetry (memory, relayed to dashboards), durable facts
(events: committed before the hub acknowledges them) and status reconciliation:
on reconnect the agent's own order progress decides where its ride stands.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from datetime import UTC, datetime, timedelta

from protocol.agent_link import (
    FIELD_EVENT_KINDS,
    Event,
    Hello,
    OrderProgress,
    Pose,
    State,
    Telemetry,
)
from protocol.states import RideStatus, RobotStatus
from server.db.models import Ride, Robot
from server.db.session import Database
from server.link.errors import FrameRefused
from server.schemas import BlockedPublic, PointPublic
from server.services.agent_event_marks import DbEventSeqStore
from server.services.dispatch_link import OrderSender
from server.services.docking_help import note_state, record_blocked
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import arrival_phase, marks_of, ride_phase
from server.services.progress import (
    abort_ride,
    advance,
    effective_phase,
    fail_ride,
    finish_ride,
    phase_needed,
    reached,
    stall,
)
from server.services.robots import ensure_robot, resumed_status
from server.services.state_reconciler import StateReconciler
from server.services.traffic import TrafficService
from server.services.transitions import move_robot
from server.services.unit_of_work import Unit, unit_of_work
from server.services.views import ride_public

log = logging.getLogger("towfleet.dispatcher")
B = RobotStatus
FAULT_EVENTS = frozenset({"lane_lost", "coupling_fault", "order_failed"})
CLEARS_BLOCKED = FAULT_EVENTS | {"completed", "cancelled", "unblocked"}
POSITION_RELAY_S = 0.2  # [s] positions between states reach dashboards at 5 Hz at most


def robot_actor(robot_id: str) -> str:
    return f"robot:{robot_id}"


class AgentListenerService:
    def __init__(
        self,
        *,
        db: Database,
        bus: EventBus,
        fleet: Fleet,
        floor: FloorPlan,
        sender: OrderSender,
        reconciler: StateReconciler,
        marks: DbEventSeqStore,
        wake: Callable[[], None],
        traffic: TrafficService | None = None,
    ) -> None:
        self.db = db
        self.bus = bus
        self.fleet = fleet
        self.floor = floor
        self.sender = sender
        self.reconciler = reconciler
        self.marks = marks
        self.wake = wake
        self.traffic = traffic
        # Set while the dispatcher stops: links it closes itself are not robots going silent.
        self.shutting_down = False
        self._relayed: dict[str, datetime] = {}  # robot -> last position relayed
        self._blocked_resources: dict[str, str] = {}  # robot -> the resource its block holds

    async def on_connect(self, robot_id: str, hello: Hello) -> None:
        """Online again: status from the table, the ride reconciled with ``hello.progress``."""
        live = self.fleet.live_of(robot_id)
        live.last_seen_at = datetime.now(UTC)
        live.order_id = hello.progress.order_id if hello.progress else None
        live.flags = None
        live.commanded = None  # a new link's states are newer than any command before it
        live.signature = None
        actor = robot_actor(robot_id)
        # Events the agent will replay now carry the reasons; let them settle the ride.
        replaying = hello.last_event_seq > await self.marks.last_applied(
            robot_id, hello.agent_session
        )
        async with unit_of_work(self.db, self.bus) as unit:
            robot = await ensure_robot(unit, robot_id, name=None, actor=actor)
            robot.last_seen_at = live.last_seen_at
            if robot.status == B.OFFLINE:
                move_robot(
                    unit,
                    self.fleet,
                    robot,
                    resumed_status(robot),
                    actor=actor,
                    reason="agent connected",
                )
            ride = await unit.session.get(Ride, robot.ride_id) if robot.ride_id else None
            if ride is not None:
                await self._reconcile(unit, robot, ride, hello.progress, replaying=replaying)
        self.reconciler.forget(robot_id)
        self.wake()

    async def _reconcile(
        self,
        unit: Unit,
        robot: Robot,
        ride: Ride,
        progress: OrderProgress | None,
        *,
        replaying: bool,
    ) -> None:
        actor = robot_actor(robot.id)
        if progress is not None and progress.order_id == ride.order_id:
            if progress.status != "executing" and progress.status != "paused" and replaying:
                return  # finished or failed: the replayed events say how, with the reason
            if progress.status == "finished":
                await finish_ride(unit, self.fleet, ride, robot, actor=actor)
            elif progress.status in ("failed", "cancelled"):
                await abort_ride(
                    unit,
                    self.fleet,
                    ride,
                    robot,
                    actor=actor,
                    reason=f"order {progress.status} on the robot",
                )
            else:
                phase = ride_phase(marks_of(ride), progress.last_node_index, mode=None)
                await advance(
                    unit,
                    ride,
                    phase or RideStatus.TO_PICKUP,
                    actor=actor,
                    reason=f"agent at node {progress.last_node_id}",
                )
            return
        # The agent does not know the ride's order (it restarted, or never got it).
        phase = await effective_phase(unit, ride)
        if phase.patient_on_board:
            self.fleet.live_of(robot.id).resume_ride_id = ride.id
        else:
            await abort_ride(
                unit, self.fleet, ride, robot, actor=actor, reason="the agent lost the ride's order"
            )

    async def on_disconnect(self, robot_id: str) -> None:
        if self.shutting_down:
            return  # the agents reconnect to the next dispatcher, which reconciles them
        async with unit_of_work(self.db, self.bus) as unit:
            robot = await unit.session.get(Robot, robot_id)
            if robot is None:
                return
            ride = await unit.session.get(Ride, robot.ride_id) if robot.ride_id else None
            stall(
                unit,
                self.fleet,
                robot,
                ride,
                actor=robot_actor(robot_id),
                reason="agent link closed",
            )
            live = self.fleet.live.get(robot_id)
            if live is not None and live.last_seen_at is not None:
                robot.last_seen_at = live.last_seen_at

    async def on_state(self, robot_id: str, state: State) -> None:
        """Live telemetry and reconciliation; a pose off the map's floor refuses the state."""
        off = self.floor.off_floor(state.pose.x_m, state.pose.y_m)
        if off is not None:
            raise FrameRefused(f"state.pose.{off[0]}", off[1])
        live = self.fleet.live_of(robot_id)
        live.last_seen_at = datetime.now(UTC)
        live.pose = (state.pose.x_m, state.pose.y_m, state.pose.yaw_rad)
        live.battery_soc = state.battery_soc
        live.mode = state.mode
        live.order_id = state.order_id
        live.speed_mps = state.speed_mps
        live.cross_track_m = state.cross_track_m
        # the thumbnails went out with the telemetry that brought them
        self.bus.publish("robot.telemetry", live.telemetry_data(images=False))
        if note_state(live, state):
            await self._publish_ride_of(robot_id)
        await self.reconciler.apply_state(robot_id, state)
        if self.traffic is not None:
            await self.traffic.on_state(robot_id, state)

    async def on_position(self, robot_id: str, pose: Pose) -> None:
        """A VDA 5050 visualization (10 Hz): the live pose, relayed at the state's 5 Hz at most."""
        if self.floor.off_floor(pose.x_m, pose.y_m) is not None:
            return
        live = self.fleet.live_of(robot_id)
        live.last_seen_at = now = datetime.now(UTC)
        live.pose = (pose.x_m, pose.y_m, pose.yaw_rad)
        last = self._relayed.get(robot_id)
        if last is None or (now - last).total_seconds() >= POSITION_RELAY_S:
            self._relayed[robot_id] = now
            self.bus.publish("robot.telemetry", live.telemetry_data(images=False))

    async def _publish_ride_of(self, robot_id: str) -> None:
        """A ``ride.updated`` event for the robot's ride (its ``docking_blocked`` changed)."""
        async with self.db.read() as session:
            robot = await session.get(Robot, robot_id)
            ride = await session.get(Ride, robot.ride_id) if robot and robot.ride_id else None
        if ride is not None:
            blocked = self.fleet.live_of(robot_id).docking_blocked
            view = ride_public(ride, docking_blocked=blocked)
            self.bus.publish("ride.updated", view.model_dump(mode="json"))

    async def on_telemetry(self, robot_id: str, telemetry: Telemetry) -> None:
        live = self.fleet.live_of(robot_id)
        live.extras = {
            "waypoints": [list(p) for p in telemetry.waypoints],
            "arc": [list(p) for p in telemetry.virtual_arc] or None,
            "thumbnail_jpeg_b64": telemetry.camera_jpeg_b64,
            "mask_png_b64": telemetry.lane_mask_png_b64,
        }
        self.bus.publish("robot.telemetry", live.telemetry_data())

    async def on_event(self, robot_id: str, event: Event) -> None:
        """Apply one event durably (the hub acknowledges it after this returns).

        ``FrameRefused`` (nothing applied, not acknowledged): an event without its
        ``order_id``, or one its ride's progress has not reached.
        """
        if event.order_id is None:
            raise FrameRefused("event.order_id", f"a {event.kind} event must name its order")
        async with unit_of_work(self.db, self.bus) as unit:
            # The mark commits with the event's effects: applied exactly once, even across a crash.
            await self.marks.record(unit.session, robot_id, event.agent_session, event.seq)
            await self._apply_event(unit, robot_id, event)
        self.marks.remember(robot_id, event.agent_session, event.seq)
        self.wake()

    async def _apply_event(self, unit: Unit, robot_id: str, event: Event) -> None:
        actor = robot_actor(robot_id)
        robot = await ensure_robot(unit, robot_id, name=None, actor=actor)
        if event.kind in FIELD_EVENT_KINDS or event.kind in CLEARS_BLOCKED:
            self._field_event(unit, robot, event)
        if event.kind in FIELD_EVENT_KINDS:
            return
        ride = await unit.session.get(Ride, robot.ride_id) if robot.ride_id else None
        if event.kind == "order_failed" and self._refused(robot_id, event):
            # Refused (busy with another order, e-stopped): the robot is fine, the ride waits.
            if ride is not None and event.order_id == ride.order_id:
                why = f"order {event.order_id} refused by the robot: {event.reason}"
                await abort_ride(unit, self.fleet, ride, robot, actor=actor, reason=why)
            return
        current = ride.order_id if ride is not None else self.fleet.live_of(robot_id).order_id
        if event.order_id != current:
            # An old order's news (a return order the ride replaced): on record, no effect.
            log.info(
                "robot %s: %s event for order %s ignored (its current order is %s)",
                robot_id,
                event.kind,
                event.order_id,
                current,
            )
            return
        if event.kind in FAULT_EVENTS:
            reason = _fault_reason(event)
            if robot.status not in (B.FAULT, B.OFFLINE):
                move_robot(unit, self.fleet, robot, B.FAULT, actor=actor, reason=reason)
            if ride is not None:
                await abort_ride(unit, self.fleet, ride, robot, actor=actor, reason=reason)
            return
        if ride is not None:
            await self._ride_event(unit, robot, ride, event, actor)

    async def _ride_event(
        self, unit: Unit, robot: Robot, ride: Ride, event: Event, actor: str
    ) -> None:
        await _check_progress(unit, ride, event)
        if event.kind in ("docked", "dock_failed", "cancelled", "completed"):
            self.fleet.live_of(robot.id).docking_blocked = None  # the wait, if any, is over
        if event.kind == "arrived":
            where = f"{event.station or event.node_id} {arrival_confirmation(event.tag_id)}"
            log.info("robot %s: ride %s arrived at %s", robot.id, ride.id, where)
            phase = arrival_phase(marks_of(ride), event.node_id)
            if phase is not None:
                await advance(unit, ride, phase, actor=actor, reason=f"arrived at {where}")
        elif event.kind == "docked":
            await advance(
                unit, ride, RideStatus.TOWING, actor=actor, reason=f"docked at {ride.pickup}"
            )
        elif event.kind == "dock_blocked" and ride.status == RideStatus.DOCKING:
            log.info(
                "robot %s: ride %s docking waits for staff: %s", robot.id, ride.id, event.reason
            )
            record_blocked(unit, self.fleet, ride, robot.id, event.reason, actor=actor)
        elif event.kind == "dock_failed":
            fail_ride(
                unit,
                self.fleet,
                ride,
                robot,
                actor=actor,
                reason=f"docking failed at {ride.pickup}: {event.reason}",
            )
        elif event.kind == "completed":
            await finish_ride(unit, self.fleet, ride, robot, actor=actor)
        elif event.kind == "cancelled":
            await abort_ride(
                unit,
                self.fleet,
                ride,
                robot,
                actor=actor,
                reason=event.reason or "cancelled on the robot",
            )

    def _field_event(self, unit: Unit, robot: Robot, event: Event) -> None:
        """The protective field's news: ``blocked`` shows on the robot until it drives on
        (``unblocked``) or its order ends; an emergency stop goes on the log."""
        live = self.fleet.live_of(robot.id)
        if event.kind == "emergency_stop":
            log.warning("robot %s: emergency stop: %s", robot.id, event.reason)
            return
        if event.kind == "blocked":
            held = timedelta(seconds=event.blocked_for_s or 0.0)
            at = event.obstacle_at
            live.blocked = BlockedPublic(
                obstacle=event.obstacle or "obstacle",
                since=datetime.now(UTC) - held,
                reason=event.reason,
                at=None if at is None else PointPublic(x=at.x_m, y=at.y_m),
            )
            log.info("robot %s: blocked: %s", robot.id, event.reason)
            self._block_resource(robot.id, live.blocked)
        elif live.blocked is not None:
            live.blocked = None
            self._unblock_resource(robot.id)
        else:
            return
        fleet = self.fleet
        unit.emit("robot.updated", robot.id, lambda: fleet.view(robot).model_dump(mode="json"))

    def _block_resource(self, robot_id: str, blocked: BlockedPublic) -> None:
        """Traffic grants nobody the resource ahead of a held robot (server.services.traffic).

        Not for another robot: where robots are is the traffic manager's own business
        (it reserved the floor for them), and one followed too closely is no obstacle
        to route round. A depth camera cannot tell a robot from a bed: an obstacle seen
        where traffic knows another robot stands is that robot (a traffic wait, resolved
        in the wait-for graph), not a blocked resource."""
        if self.traffic is None or blocked.obstacle == "robot":
            return
        at = blocked.at
        if at is not None and self.traffic.robot_near(robot_id, at.x, at.y) is not None:
            return
        resource = self.traffic.blockages.on_blocked(
            robot_id, what=blocked.obstacle, since=blocked.since
        )
        if resource is not None:
            self._blocked_resources[robot_id] = resource

    def _unblock_resource(self, robot_id: str) -> None:
        resource = self._blocked_resources.pop(robot_id, None)
        if resource is not None and self.traffic is not None:
            self.traffic.blockages.on_unblocked(resource)

    def _refused(self, robot_id: str, event: Event) -> bool:
        """An order the robot never ran: its states show another order (or none).

        A failure of the order it runs comes after states showing that order (they
        go over the same link, in order), so only a refused order fails unseen.
        """
        return (
            event.order_id is not None and event.order_id != self.fleet.live_of(robot_id).order_id
        )


async def _check_progress(unit: Unit, ride: Ride, event: Event) -> None:
    """``FrameRefused`` unless the ride got as far as ``event`` needs (docked before towing,
    towing before completed): a robot cannot report steps its ride never took."""
    needed = phase_needed(event.kind, arrival_phase(marks_of(ride), event.node_id))
    if needed is None:
        return
    phase = await effective_phase(unit, ride)
    if not reached(phase, needed):
        raise FrameRefused(
            "event.kind",
            f"a {event.kind} event for order {event.order_id}, but ride {ride.id} is "
            f"{phase.value}: it must be {needed.value} first",
        )


def arrival_confirmation(tag_id: int | None) -> str:
    """How the robot knew it had arrived: a floor tag near the node, or its pose sensor
    alone since the last fix (the node's tag missing, dirty or not in view)."""
    return "(no tag: dead reckoning)" if tag_id is None else f"(tag {tag_id})"


def _fault_reason(event: Event) -> str:
    text = {
        "lane_lost": "lane lost",
        "coupling_fault": "coupling fault",
        "order_failed": "order failed",
    }
    base = text.get(event.kind, event.kind)
    if event.pose is not None:
        base += f" at ({event.pose.x_m:.2f}, {event.pose.y_m:.2f})"
    return f"{base}: {event.reason}" if event.reason else base
