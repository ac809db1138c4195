"""The mission executor: one agent-link ``Order`` driven node by node and edge by edge.

``tick()`` runs once per control period on the robot's clock. States and their
transitions (``TRANSITIONS``; anything else raises):

    IDLE -> DRIVING (an order's run) | DOCKING | UNDOCKING | CHARGING | WAITING
    DRIVING -> DOCKING | UNDOCKING | CHARGING | WAITING | DRIVING | FINISHED | FAILED
    DOCKING -> DRIVING (towing) | WAITING | FINISHED | FAILED  (a chair out of reach: DOCKING holds,
               ``dock_blocked`` and a state warning, until ``retry_docking`` or its limit)
    UNDOCKING -> DRIVING | WAITING | FINISHED | FAILED
    WAITING at the base's end (the last released node) -> DRIVING once an order update
               with a higher ``order_update_id`` releases the next edge
    any active state -> CANCELLED (no patient) | HOLDING (patient on board)

The executor owns that state, the order, the chair on board and what the
dispatcher is told; the activity it runs (``Activities``: a run of edges or a
node action) reads the robot through one ``MissionContext`` and returns how it
ended (``outcomes.py``), which the executor applies. Pause and e-stop overlay
every state (``instant_actions.Flags``): the activity is suspended, the wheels
brake (pause) or cut (e-stop), and it resumes from rest. Every fact the
dispatcher must know is queued as a ``MissionEvent``.
"""

from __future__ import annotations

from protocol.agent_link import (
    EventKind,
    InstantActionType,
    NodeActionType,
    Order,
    OrderNode,
    OrderProgress,
    OrderStatus,
    RobotMode,
)
from protocol.geometry import Pose2D
from protocol.robot import WheelchairModel
from robot_agent.mission.activities import Activities, Timed
from robot_agent.mission.context import MissionContext
from robot_agent.mission.dock_types import DockResult
from robot_agent.mission.docking import DockingSequence
from robot_agent.mission.edge_run import RunDriver
from robot_agent.mission.events import ErrorLevel, ExecutorStatus, MissionError, MissionEvent
from robot_agent.mission.instant_actions import Brake, Flags, cancel_policy
from robot_agent.mission.outcomes import (
    ActionDone,
    Arrived,
    Docked,
    Failed,
    NeedsStaff,
    Outcome,
    Undocked,
)
from robot_agent.mission.states import ACTIVE, ORDER_STATUS, MissionState, check_transition
from robot_agent.mission.states import MissionState as S
from robot_agent.mission.undocking import UndockingSequence
from robot_agent.mission.watchdog import ControlWatchdog

STAFF_CODES = ("chair_out_of_reach", "chair_not_found")  # a docking waiting for staff
ACTION_STATES: dict[NodeActionType, MissionState] = {
    "dock": S.DOCKING,
    "undock": S.UNDOCKING,
    "charge": S.CHARGING,
    "stop": S.WAITING,
}


class MissionExecutor:
    """Executes one order at a time on the robot of ``context``; see the module docstring."""

    def __init__(self, context: MissionContext, *, watchdog: ControlWatchdog | None = None) -> None:
        """``watchdog``: fed every tick; its trips restart the activity from rest."""
        self.context = context
        self.watchdog = watchdog
        self.flags = Flags()
        self.activities = Activities(context)
        self.state = S.IDLE
        self.order: Order | None = None
        self.node_index = 0
        self.chair: WheelchairModel | None = None  # the chair on the pads: a patient on board
        self.events: list[MissionEvent] = []
        self.dock_results: list[DockResult] = []  # every finished docking, for reports
        self.errors: dict[str, MissionError] = {}
        self._brake = Brake(
            context.hardware,
            context.robot.drive,
            decel_mps2=context.settings.safe_stop_decel_mps2,
            jerk_mps3=context.agent.jerk_max_mps3,
        )
        self._brake_running = False
        self._suspended = False
        self._last_t: float | None = None
        self.awaiting_release = False  # stopped at the base's end: the next edge is not released

    # --- the dispatcher's side ---------------------------------------------------------

    @property
    def patient_on_board(self) -> bool:
        return self.chair is not None

    def accept_order(self, order: Order) -> str | None:
        """Start (or ignore a re-sent) order; returns why it was refused, else None."""
        current = self.order
        same = current is not None and current.order_id == order.order_id
        if same and current is not None and order.order_update_id <= current.order_update_id:
            return None  # the same order again (a replay after a reconnect)
        if same and current is not None:
            return self._update(order)
        if self.patient_on_board and order.edges and order.edges[0].drive_mode != "towing":
            reason = f"order {order.order_id} refused: a patient is on board and it does not tow"
            self._error("order_refused", "warning", reason)
            return reason
        self.activities.abort_current(f"superseded by order {order.order_id}")
        self.order, self.node_index = order, 0
        self.awaiting_release = False
        self.errors.pop("lane_lost", None)
        self.errors.pop("order_refused", None)
        self._start_node(0)
        return None

    def _update(self, order: Order) -> str | None:
        """A higher update of the running order: its base extended (VDA 5050). The robot
        goes on from the node it reached; waiting at the old base's end, it drives on."""
        assert self.order is not None
        reached = self.order.nodes[self.node_index].node_id
        if [n.node_id for n in order.nodes[: self.node_index + 1]] != [
            n.node_id for n in self.order.nodes[: self.node_index + 1]
        ]:
            reason = f"update {order.order_update_id} of {order.order_id} lacks node {reached!r}"
            self._error("order_refused", "warning", reason)
            return reason
        self.order = order
        if self.awaiting_release and self.state is S.WAITING and self._released_ahead():
            self.awaiting_release = False
            self._node_done()
        return None

    def _released_ahead(self) -> bool:
        order = self.order
        assert order is not None
        return self.node_index >= len(order.edges) or order.edges[self.node_index].released

    def instant_action(self, action: InstantActionType, *, order_id: str | None = None) -> None:
        if action == "cancel":
            self._cancel(order_id)
        elif action == "retry_docking":
            if self.activities.retry_docking():  # ignored unless a docking waits for staff
                self._clear_staff_errors()
        elif self.flags.apply(action):
            self._brake_running = False
            if action == "estop":
                self.context.drive.stop()
                self.context.hardware.command_expander("hold")
            if not self.flags.holding and self._suspended:
                self._suspended = False
                self.activities.restart()

    def _cancel(self, order_id: str | None) -> None:
        order = self.order
        if order is None or order_id not in (None, order.order_id):
            return
        policy = cancel_policy(
            order_active=self.state in ACTIVE, patient_on_board=self.patient_on_board
        )
        if policy == "ignore":
            return
        if policy == "hold_patient":
            self.activities.stop_at_safe_point()
            self._to(S.HOLDING)
            reason = "cancelled with a patient on board: holding at the next safe point for staff"
            self._error("holding_patient", "warning", reason)
            self._event("cancelled", reason=reason)
            return
        self.activities.abort_current("order cancelled")
        self.awaiting_release = False
        self._to(S.CANCELLED)
        self._event("cancelled", reason="cancelled by the dispatcher before pickup")

    # --- the control loop ------------------------------------------------------------

    def tick(self) -> None:
        hardware = self.context.hardware
        now = hardware.now_s()
        dt = (
            self.context.agent.control_dt_s
            if self._last_t is None
            else max(now - self._last_t, 1e-6)
        )
        self._last_t = now
        if self.watchdog is not None:
            self.watchdog.feed()
            if self.watchdog.take_trip():
                self._error(
                    "control_loop_stalled", "warning", "control loop stalled: wheels were stopped"
                )
                self.activities.restart()
        self.context.localization.update_pose(hardware.read_pose())
        if self.flags.holding:
            self._hold(dt)
        elif self.awaiting_release:
            self.context.drive.stop()
        else:
            outcome = self.activities.step(dt)
            if outcome is not None:
                self._apply(outcome)
        self._field_events()
        self.activities.feed_localization()

    def _field_events(self) -> None:
        """The protective field's news (blocked, unblocked, emergency stops) as events."""
        guard = self.context.guard
        if guard is None or not guard.notices:
            return
        pose = self.context.localization.robot_pose
        for notice in guard.drain():
            what = f"an {notice.what}" if notice.what[:1] in "aeiou" else f"a {notice.what}"
            reason = {
                "blocked": f"blocked by {what} {notice.clearance_m:.2f} m ahead for "
                f"{notice.held_s:.0f} s",
                "unblocked": f"the way is clear again after {notice.held_s:.0f} s",
                "emergency_stop": f"hard stop at {notice.speed_mps:.2f} m/s for {what} "
                f"{notice.clearance_m:.2f} m ahead",
            }[notice.kind]
            order_id = self.order.order_id if self.order else None
            at = None
            if notice.at_r is not None:
                seen = pose.compose(Pose2D(notice.at_r[0], notice.at_r[1], 0.0))
                at = (round(seen.x_m, 3), round(seen.y_m, 3))
            self.events.append(
                MissionEvent(
                    notice.kind,
                    order_id,
                    self.context.hardware.now_s(),
                    reason=reason,
                    pose=pose,
                    obstacle=notice.what if notice.kind != "unblocked" else None,
                    blocked_for_s=notice.held_s if notice.kind != "emergency_stop" else None,
                    obstacle_at=at,
                )
            )

    def _hold(self, dt_s: float) -> None:
        """Paused or e-stopped: nothing but stopping happens."""
        self._suspended = True
        self.activities.suspend()
        if self.flags.estopped:
            self.context.drive.stop()
        elif not self._brake_running:
            self._brake.start()
            self._brake_running = True
        else:
            self._brake.step(dt_s)

    # --- node by node ---------------------------------------------------------------

    def _apply(self, outcome: Outcome) -> None:
        """What the end of an activity means for the order (``outcomes.py``)."""
        match outcome:
            case Arrived(node_index=index, tag_id=tag_id):
                self._arrived(index, tag_id)
            case ActionDone():
                self._next_action()
            case Docked(result=result):
                self.dock_results.append(result)
                self.chair = result.model
                self._event("docked", node=self._node())
                self._next_action()
            case Undocked():
                self.chair = None
                self._event("undocked", node=self._node())
                self._next_action()
            case Failed():
                self._fail(outcome)
            case NeedsStaff(code=code, reason=reason):
                self._clear_staff_errors()
                self._error(code, "warning", reason)
                self._event(
                    "dock_blocked",
                    node=self._node(),
                    reason=reason,
                    pose=self.context.localization.robot_pose,
                )

    def _start_node(self, index: int) -> None:
        """At node ``index``: run its actions, then drive on (or finish)."""
        assert self.order is not None
        self.node_index = index
        self.activities.begin_node(self.order.nodes[index])
        self._next_action()

    def _next_action(self) -> None:
        action = self.activities.start_next()
        if action is None:
            self._node_done()
        else:
            self._to(ACTION_STATES[action.action_type])

    def _node_done(self) -> None:
        """The node's actions are done: drive the next run, or the order is complete."""
        assert self.order is not None
        if self.node_index >= len(self.order.nodes) - 1:
            self._to(S.FINISHED)
            self._event("completed")
            return
        if not self._released_ahead():
            self.awaiting_release = True  # the base ends here: wait for the next release
            self._to(S.WAITING)
            return
        self._to(S.DRIVING)
        grip = self.dock_results[-1].grip if self.chair is not None and self.dock_results else None
        self.activities.start_run(self.order, self.node_index, chair=self.chair, grip=grip)

    def _arrived(self, node_index: int, tag_id: int | None) -> None:
        """A run reached its end node; ``tag_id``: the floor tag that confirmed it."""
        assert self.order is not None
        node = self.order.nodes[node_index]
        self.node_index = node_index
        if node.kind == "station":
            self._event("arrived", node=node, tag_id=tag_id)
        self._start_node(node_index)

    def _fail(self, failure: Failed) -> None:
        if failure.dock is not None:
            self.dock_results.append(failure.dock)
        if failure.kind == "coupling_fault":
            self.chair = None  # the casters left the pads: the robot holds no chair
        self.context.drive.stop()
        self._to(S.FAILED)
        if failure.fatal_code is not None:
            self._error(failure.fatal_code, "fatal", failure.reason)
        pose = self.context.localization.robot_pose
        self._event(failure.kind, reason=failure.reason, pose=pose)

    # --- bookkeeping ----------------------------------------------------------------

    def _node(self) -> OrderNode:
        assert self.order is not None
        return self.order.nodes[self.node_index]

    def _to(self, state: MissionState) -> None:
        check_transition(self.state, state)
        if self.state is S.DOCKING and state is not S.DOCKING:
            self._clear_staff_errors()
        self.state = state

    def _clear_staff_errors(self) -> None:
        for code in STAFF_CODES:
            self.errors.pop(code, None)

    def _event(
        self,
        kind: EventKind,
        *,
        node: OrderNode | None = None,
        reason: str | None = None,
        pose: Pose2D | None = None,
        tag_id: int | None = None,
    ) -> None:
        order_id = self.order.order_id if self.order else None
        event = MissionEvent(
            kind,
            order_id,
            self.context.hardware.now_s(),
            node_id=node.node_id if node is not None else None,
            station=node.station if node is not None else None,
            reason=reason,
            pose=pose,
            tag_id=tag_id,
        )
        self.events.append(event)

    def _error(self, code: str, level: ErrorLevel, message: str) -> None:
        self.errors[code] = MissionError(code, level, message)

    def drain_events(self) -> list[MissionEvent]:
        events, self.events = self.events, []
        return events

    # --- what the executor reports --------------------------------------------------

    def mode(self) -> RobotMode:
        current = self.activities.current
        if isinstance(current, DockingSequence | UndockingSequence):
            return "docking"
        if self.chair is not None:
            return "towing"
        return "standalone" if isinstance(current, RunDriver) else "idle"

    def phase(self) -> str:
        """The ride phase for trajectories and fleet counts: to_pickup, docking, towing, ..."""
        current = self.activities.current
        if self.state is S.HOLDING:
            return "holding"
        if isinstance(current, DockingSequence):
            return "docking"
        if isinstance(current, UndockingSequence):
            return "undocking"
        if isinstance(current, Timed):
            return "charging" if current.kind == "charge" else "waiting"
        if self.chair is not None:
            return "towing"
        if isinstance(current, RunDriver):
            order = self.order
            docks_ahead = order is not None and any(
                a.action_type == "dock" for n in order.nodes[self.node_index :] for a in n.actions
            )
            return "to_pickup" if docks_ahead else "returning"
        return "idle"

    def progress(self) -> OrderProgress | None:
        order = self.order
        if order is None:
            return None
        status: OrderStatus = ORDER_STATUS.get(self.state, "executing")  # type: ignore[assignment]
        if self.flags.holding and status == "executing":
            status = "paused"
        run = self.activities.run
        # a run drives on through the nodes between its edges (a change of tape): the last
        # node passed is the start of the edge it is on, and the distance is along that edge
        index = max(self.node_index, run.edge_index) if run is not None else self.node_index
        node: OrderNode = order.nodes[index]
        return OrderProgress(
            order_id=order.order_id,
            order_update_id=order.order_update_id,
            last_node_index=index,
            last_node_id=node.node_id,
            edge_distance_done_m=max(0.0, run.edge_done_m() if run is not None else 0.0),
            status=status,
        )

    def status(self) -> ExecutorStatus:
        run = self.activities.run
        driving = run is not None and self.state is S.DRIVING and not self.flags.holding
        for tag_id in self.context.localization.missing:
            self._error(
                f"tag_{tag_id}_missing",
                "warning",
                f"floor tag {tag_id} expected but not seen: missing or dirty",
            )
        return ExecutorStatus(
            pose=self.context.localization.robot_pose,
            mode=self.mode(),
            phase=self.phase(),
            speed_mps=run.speed_mps if run is not None else 0.0,
            cross_track_m=run.cross_track_m() if run is not None else 0.0,
            paused=self.flags.paused,
            estopped=self.flags.estopped,
            driving=driving,
            errors=tuple(self.errors.values()),
        )

    def robot_pose(self) -> Pose2D:
        return self.context.localization.robot_pose
