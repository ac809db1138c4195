"""The mission executor: one agent-link ``Order`` driven node by node and edge by edge.

``tick()`` runs once per control period on the robot's clock. States and their
transitions (``TRANSITIONS``; anything else raises):

    IDLE -> DRIVING (an order's run) | DOCKING | UNDOCKING | CHARGING | WAITING
    DRIVING -> DOCKING | UNDOCKING | CHARGING | WAITING | DRIVING | FINISHED | FAILED
    DOCKING -> DRIVING (towing) | FINISHED | FAILED
    UNDOCKING -> DRIVING | FINISHED | FAILED
    any active state -> CANCELLED (no patient) | HOLDING (patient on board)

Pause and e-stop overlay every state (``instant_actions.Flags``): the activity is
suspended, the wheels brake (pause) or cut (e-stop), and it resumes from rest.
Every fact the dispatcher must know is queued as a ``MissionEvent``.
"""

from __future__ import annotations

from protocol.agent_link import InstantActionType, Order, OrderNode, OrderProgress, OrderStatus
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import RobotSpec, WheelchairModel
from robot_agent.hardware import Hardware
from robot_agent.mission.activities import Activities, NodeWork
from robot_agent.mission.confirmation import NodeConfirmer
from robot_agent.mission.docking import DockResult
from robot_agent.mission.edge_run import RunDriver
from robot_agent.mission.events import ExecutorStatus, MissionError, MissionEvent
from robot_agent.mission.frame_tap import FrameTap
from robot_agent.mission.instant_actions import Brake, Flags, cancel_policy
from robot_agent.mission.localization import Localization
from robot_agent.mission.motion import Drive
from robot_agent.mission.settings import MissionSettings
from robot_agent.mission.states import ACTIVE, ORDER_STATUS, MissionState, check_transition
from robot_agent.mission.states import MissionState as S
from robot_agent.mission.watchdog import ControlWatchdog
from robot_agent.settings import AgentSettings
from robot_agent.vision.settings import VisionSettings


class MissionExecutor:
    """Executes one order at a time against ``hardware``; see the module docstring."""

    def __init__(
        self,
        hardware: Hardware,
        hospital: HospitalMap,
        robot: RobotSpec,
        *,
        agent: AgentSettings | None = None,
        settings: MissionSettings | None = None,
        vision: VisionSettings | None = None,
        watchdog: ControlWatchdog | None = None,
    ) -> None:
        self.hw = FrameTap(hardware)
        self.hospital = hospital
        self.robot = robot
        self.agent = agent or AgentSettings()
        self.settings = settings or MissionSettings()
        self.localization = Localization(hospital, robot, self.settings)
        self.localization.update_pose(hardware.read_pose())
        radius_m = self.settings.node_confirm_radius_m
        self.confirmer = NodeConfirmer(self.localization, radius_m=radius_m)  # reporting only
        self.drive = Drive(self.hw, robot.drive)
        self.flags = Flags()
        self.watchdog = watchdog
        self.work = Activities(self, vision or VisionSettings())
        self.state = S.IDLE
        self.order: Order | None = None
        self.node_index = 0
        self.chair: WheelchairModel | None = None  # the chair on the pads: a patient on board
        self.events: list[MissionEvent] = []
        self.dock_results: list[DockResult] = []  # every finished docking, for reports
        self.errors: dict[str, MissionError] = {}
        self._brake = Brake(
            self.hw,
            robot.drive,
            decel_mps2=self.settings.safe_stop_decel_mps2,
            jerk_mps3=self.agent.jerk_max_mps3,
        )
        self._suspended = False
        self._last_t: float | None = None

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
        if self.patient_on_board and order.edges and order.edges[0].drive_mode != "towing":
            reason = f"order {order.order_id} refused: a patient is on board and it does not tow"
            self._error("order_refused", "warning", reason)
            return reason
        self.work.abort_current(f"superseded by order {order.order_id}")
        self.order, self.node_index = order, 0
        self.errors.pop("lane_lost", None)
        self.errors.pop("order_refused", None)
        self._start_node(0)
        return None

    def instant_action(self, action: InstantActionType, *, order_id: str | None = None) -> None:
        if action == "cancel":
            self._cancel(order_id)
        elif self.flags.apply(action):
            self._brake_running = False
            if action == "estop":
                self.drive.stop()
                self.hw.command_expander("hold")
            if not self.flags.holding and self._suspended:
                self._suspended = False
                self.work.restart()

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
            self.work.stop_at_safe_point()
            self._to(S.HOLDING)
            reason = "cancelled with a patient on board: holding at the next safe point for staff"
            self._error("holding_patient", "warning", reason)
            self._event("cancelled", reason=reason)
            return
        self.work.abort_current("order cancelled")
        self._to(S.CANCELLED)
        self._event("cancelled", reason="cancelled by the dispatcher before pickup")

    # --- the control loop ------------------------------------------------------------

    def tick(self) -> None:
        now = self.hw.now_s()
        dt = self.agent.control_dt_s if self._last_t is None else max(now - self._last_t, 1e-6)
        self._last_t = now
        if self.watchdog is not None:
            self.watchdog.feed()
            if self.watchdog.take_trip():
                self._error(
                    "control_loop_stalled", "warning", "control loop stalled: wheels were stopped"
                )
                self.work.restart()
        self.localization.update_pose(self.hw.read_pose())
        if self.flags.holding:
            self._hold(dt)
        else:
            self.work.step(dt)
        self.work.feed_localization()

    def _hold(self, dt_s: float) -> None:
        """Paused or e-stopped: nothing but stopping happens."""
        self._suspended = True
        self.work.suspend()
        if self.flags.estopped:
            self.drive.stop()
        elif not self._brake_running:
            self._brake.start()
            self._brake_running = True
        else:
            self._brake.step(dt_s)

    _brake_running = False

    # --- node by node ---------------------------------------------------------------

    def _start_node(self, index: int) -> None:
        """At node ``index``: run its actions, then drive on (or finish)."""
        assert self.order is not None
        self.node_index = index
        self.work.begin_node(NodeWork(self.order.nodes[index]))

    def node_done(self) -> None:
        """The node's actions are done: drive the next run, or the order is complete."""
        assert self.order is not None
        if self.node_index >= len(self.order.nodes) - 1:
            self._to(S.FINISHED)
            self._event("completed")
            return
        self._to(S.DRIVING)
        self.work.drive_from(self.node_index)

    def arrived(self, node_index: int, *, tag_id: int | None = None) -> None:
        """A run reached its end node; ``tag_id``: the floor tag that confirmed it."""
        assert self.order is not None
        node = self.order.nodes[node_index]
        self.node_index = node_index
        if node.kind == "station":
            self._event("arrived", node_id=node.node_id, station=node.station, tag_id=tag_id)
        self._start_node(node_index)

    def fail(self, kind: str, reason: str, *, fatal_code: str | None = None) -> None:
        self.drive.stop()
        self._to(S.FAILED)
        if fatal_code is not None:
            self._error(fatal_code, "fatal", reason)
        pose = self.localization.robot_pose
        self._event(kind, reason=reason, pose=pose)  # type: ignore[arg-type]

    # --- bookkeeping ----------------------------------------------------------------

    def set_state(self, state: MissionState) -> None:
        self._to(state)

    def _to(self, state: MissionState) -> None:
        check_transition(self.state, state)
        self.state = state

    def event(self, kind: str, **fields: object) -> None:
        self._event(kind, **fields)

    def _event(self, kind: str, **fields: object) -> None:
        order_id = self.order.order_id if self.order else None
        self.events.append(MissionEvent(kind, order_id, self.hw.now_s(), **fields))  # type: ignore[arg-type]

    def _error(self, code: str, level: str, message: str) -> None:
        self.errors[code] = MissionError(code, level, message)  # type: ignore[arg-type]

    def drain_events(self) -> list[MissionEvent]:
        events, self.events = self.events, []
        return events

    def progress(self) -> OrderProgress | None:
        order = self.order
        if order is None:
            return None
        status: OrderStatus = ORDER_STATUS.get(self.state, "executing")  # type: ignore[assignment]
        if self.flags.holding and status == "executing":
            status = "paused"
        node: OrderNode = order.nodes[self.node_index]
        return OrderProgress(
            order_id=order.order_id,
            order_update_id=order.order_update_id,
            last_node_index=self.node_index,
            last_node_id=node.node_id,
            edge_distance_done_m=max(0.0, self.work.edge_done_m()),
            status=status,
        )

    def status(self) -> ExecutorStatus:
        runner = self.work.runner
        driving = (
            isinstance(runner, RunDriver) and self.state is S.DRIVING and not self.flags.holding
        )
        for tag_id in self.localization.missing:
            self._error(
                f"tag_{tag_id}_missing",
                "warning",
                f"floor tag {tag_id} expected but not seen: missing or dirty",
            )
        return ExecutorStatus(
            pose=self.localization.robot_pose,
            mode=self.work.mode(),
            phase=self.work.phase(),
            speed_mps=runner.speed_mps if isinstance(runner, RunDriver) else 0.0,
            cross_track_m=runner.cross_track_m() if isinstance(runner, RunDriver) else 0.0,
            paused=self.flags.paused,
            estopped=self.flags.estopped,
            driving=driving,
            errors=tuple(self.errors.values()),
        )

    def robot_pose(self) -> Pose2D:
        return self.localization.robot_pose
