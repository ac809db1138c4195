"""What the executor is doing right now: a run of edges, a node action, or nothing.

``Activities`` owns the current activity (``LegRunner``, ``DockingSequence``,
``UndockingSequence``, a charge or a timed stop) and the queue of the current
node's actions, steps it, and reports back to the executor (``arrived``,
``node_done``, ``fail``). It also feeds camera frames to the fiducial
localisation: the lane follower's own frames while driving, otherwise a frame
read only when a tag is expected in view.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from protocol.agent_link import NodeAction, OrderNode, RobotMode
from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.mission.detour import (
    ChairDetour,
    approaches_from_behind,
    detour_waypoints,
    short_stop,
)
from robot_agent.mission.docking import DockingSequence, DockPhase
from robot_agent.mission.legs import LegRunner, run_end
from robot_agent.mission.states import MissionState
from robot_agent.mission.undocking import UndockingSequence, UndockPhase
from robot_agent.perception import lane_perception
from robot_agent.vision.settings import VisionSettings

if TYPE_CHECKING:
    from robot_agent.mission.executor import MissionExecutor

IDLE_LOOK_MOVE_M = 0.01  # [m] not lane following: look for tags again after this much motion
IDLE_LOOK_PERIOD_S = 1.0  # [s] or this often while standing
SAFE_STOP_M = 0.6  # [m] a cancel with a patient stops this far ahead, clear of the node


@dataclass
class NodeWork:
    node: OrderNode
    queue: deque[NodeAction] = field(default_factory=deque)

    def __post_init__(self) -> None:
        self.queue = deque(self.node.actions)


@dataclass
class Timed:
    """A charge (until full) or a timed stop action."""

    kind: str
    remaining_s: float


Activity = LegRunner | ChairDetour | DockingSequence | UndockingSequence | Timed


class Activities:
    def __init__(self, executor: MissionExecutor, vision: VisionSettings) -> None:
        self.ex = executor
        self.vision = vision
        self.perception = lane_perception(
            executor.robot.camera, vision, separate_process=executor.agent.perception_process
        )
        self.runner: Activity | None = None
        self.node: NodeWork | None = None
        self.holding = False
        self._last_look: tuple[Pose2D, float] | None = None
        self._detour_at: str | None = None  # dock node reached from behind its chair

    # --- starting things ----------------------------------------------------------------

    def begin_node(self, work: NodeWork) -> None:
        self.node = work
        self.runner = None
        self._next_action()

    def _next_action(self) -> None:
        work = self.node
        assert work is not None
        if not work.queue:
            self.runner = None
            self.ex.node_done()
            return
        action = work.queue.popleft()
        ex = self.ex
        if action.action_type == "dock":
            ex.set_state(MissionState.DOCKING)
            if self._detour_at == work.node.node_id:
                self._detour_at = None
                self.runner = self._detour(work.node, action)
                work.queue.appendleft(action)  # the docking itself once round the chair
            else:
                self.runner = self._docking(work.node, action)
        elif action.action_type == "undock":
            ex.set_state(MissionState.UNDOCKING)
            self.runner = UndockingSequence(
                hardware=ex.hw, drive=ex.drive, agent=ex.agent, settings=ex.settings
            )
        elif action.action_type == "charge":
            ex.set_state(MissionState.CHARGING)
            self.runner = Timed("charge", float("inf"))
        else:
            ex.set_state(MissionState.WAITING)
            self.runner = Timed("stop", action.duration_s)

    def _docking(self, node: OrderNode, action: NodeAction) -> DockingSequence:
        ex = self.ex
        return DockingSequence(
            station_pose(node),
            hardware=ex.hw,
            drive=ex.drive,
            robot=ex.robot,
            agent=ex.agent,
            settings=ex.settings,
            wheelchair_model=action.wheelchair_model,
        )

    def _detour(self, node: OrderNode, action: NodeAction) -> ChairDetour:
        ex = self.ex
        chair = WHEELCHAIR_CATALOG.get(action.wheelchair_model or "")
        corners = detour_waypoints(node, ex.robot, chair, approach_m=ex.settings.dock_approach_m,
                                   floor_size_m=ex.hospital.floor.size_m)  # fmt: skip
        timeout_s = ex.settings.dock_move_timeout_s
        return ChairDetour(corners, drive=ex.drive, agent=ex.agent, timeout_s=timeout_s)

    def drive_from(self, node_index: int) -> None:
        ex = self.ex
        order = ex.order
        assert order is not None
        end = order.nodes[run_end(order, node_index)]
        self.runner = LegRunner(
            order,
            node_index,
            tap=ex.hw,
            localization=ex.localization,
            hospital=ex.hospital,
            robot=ex.robot,
            agent=ex.agent,
            settings=ex.settings,
            vision=self.vision,
            perception=self.perception,
            stop_g=self._stop_point(end),
            chair=ex.chair,
            confirmer=ex.confirmer,
            grip=ex.dock_results[-1].grip if ex.chair is not None and ex.dock_results else None,
        )

    def _stop_point(self, node: OrderNode) -> tuple[float, float]:
        """Where the steered point must stop at a run's end node (G)."""
        if node.kind != "station":
            return node.position.x_m, node.position.y_m
        pose = station_pose(node)
        dock = next((a for a in node.actions if a.action_type == "dock"), None)
        order = self.ex.order
        index = next((i for i, n in enumerate(order.nodes) if n is node), -1) if order else -1
        if dock is not None and order is not None and approaches_from_behind(order, index):
            # along the station's yaw the chair is in the way: stop short, go round it
            self._detour_at = node.node_id
            chair = WHEELCHAIR_CATALOG.get(dock.wheelchair_model or "")
            short = short_stop(node, self.ex.robot, chair)
            return short.x_m, short.y_m
        if dock is not None:
            pose = pose.compose(Pose2D(self.ex.settings.dock_approach_m, 0.0, 0.0))
        elif self.ex.chair is not None:
            pose = pose.compose(Pose2D(-self.ex.chair.l_v_m, 0.0, 0.0))  # the chair's axle
        return pose.x_m, pose.y_m

    # --- stepping ---------------------------------------------------------------------

    def step(self, dt_s: float) -> None:
        runner = self.runner
        if isinstance(runner, LegRunner):
            self._step_run(runner, dt_s)
        elif isinstance(runner, ChairDetour):
            self._step_detour(runner, dt_s)
        elif isinstance(runner, DockingSequence):
            self._step_dock(runner, dt_s)
        elif isinstance(runner, UndockingSequence):
            self._step_undock(runner, dt_s)
        elif isinstance(runner, Timed):
            self._step_timed(runner, dt_s)

    def _step_run(self, runner: LegRunner, dt_s: float) -> None:
        ex = self.ex
        status = runner.step(dt_s)
        if self.holding:
            return  # stopping (or stopped) at a safe point: nothing else happens
        if ex.chair is not None and self._coupling_lost():
            return
        if status == "arrived":
            self.runner = None
            arrival = runner.arrival
            ex.arrived(runner.end_node, tag_id=arrival.tag_id if arrival is not None else None)
        elif status == "lane_lost":
            self.runner = None
            pose = ex.localization.robot_pose
            ex.fail(
                "lane_lost",
                f"lane {runner.edge.color} ({runner.edge.lane_id}) lost on edge "
                f"{runner.edge.edge_id} at ({pose.x_m:.2f}, {pose.y_m:.2f}): no tape in view",
                fatal_code="lane_lost",
            )

    def _coupling_lost(self) -> bool:
        ex = self.ex
        dock = ex.hw.read_dock()
        grip = min(dock.left_load_n, dock.right_load_n)
        if dock.stopper_closed and grip > ex.settings.dock_contact_load_n:
            return False
        self.runner = None
        ex.chair = None
        ex.fail(
            "coupling_fault",
            f"the casters left the pads while towing (stopper "
            f"{'closed' if dock.stopper_closed else 'open'}, loads {dock.left_load_n:.0f} / "
            f"{dock.right_load_n:.0f} N): stopped, the wheelchair needs staff",
            fatal_code="coupling_fault",
        )
        return True

    def _step_detour(self, detour: ChairDetour, dt_s: float) -> None:
        if detour.step(self.ex.localization.robot_pose, dt_s):
            self._next_action()  # the dock action, put back in front of the queue
        elif detour.failed:
            self.runner = None
            self.ex.fail("dock_failed", detour.reason())

    def _step_dock(self, seq: DockingSequence, dt_s: float) -> None:
        ex = self.ex
        phase = seq.step(ex.localization.robot_pose, dt_s)
        node = self.node.node if self.node else None
        if seq.result is not None:
            ex.dock_results.append(seq.result)
        if phase is DockPhase.DOCKED and seq.result is not None:
            ex.chair = seq.result.model
            ex.event("docked", node_id=node.node_id if node else None,
                     station=node.station if node else None)  # fmt: skip
            self._next_action()
        elif phase is DockPhase.FAILED and seq.result is not None:
            self.runner = None
            ex.fail("dock_failed", seq.result.reason)

    def _step_undock(self, seq: UndockingSequence, dt_s: float) -> None:
        ex = self.ex
        phase = seq.step(ex.localization.robot_pose, dt_s)
        node = self.node.node if self.node else None
        if phase is UndockPhase.DONE:
            ex.chair = None
            ex.event("undocked", node_id=node.node_id if node else None,
                     station=node.station if node else None)  # fmt: skip
            self._next_action()
        elif phase is UndockPhase.FAILED:
            self.runner = None
            ex.fail("order_failed", seq.reason)

    def _step_timed(self, timed: Timed, dt_s: float) -> None:
        self.ex.drive.stop()
        if timed.kind == "charge":
            battery = self.ex.hw.read_battery()
            if battery.state_of_charge >= self.ex.settings.charge_full_soc:
                self._next_action()
            return
        timed.remaining_s -= dt_s
        if timed.remaining_s <= 0.0:
            self._next_action()

    # --- interruptions ----------------------------------------------------------------

    def suspend(self) -> None:
        if isinstance(self.runner, DockingSequence) and self.runner.phase is DockPhase.EXPAND:
            self.ex.hw.command_expander("hold")

    def restart(self) -> None:
        runner = self.runner
        if isinstance(runner, LegRunner | ChairDetour):
            runner.restart()
        elif isinstance(runner, DockingSequence):
            runner.resume()

    def stop_at_safe_point(self) -> None:
        """Cancel with a patient: brake to a stop clear of nodes; stay docked."""
        self.holding = True
        runner = self.runner
        if isinstance(runner, LegRunner):
            runner.stop_within(SAFE_STOP_M)
        else:
            if isinstance(runner, DockingSequence) and not runner.done:
                runner.abort("cancelled with the chair on the deck: pads released")
            self.runner = None
            self.ex.drive.stop()

    def abort_current(self, reason: str) -> None:
        runner = self.runner
        if isinstance(runner, DockingSequence) and not runner.done:
            runner.abort(reason)
        self.runner = None
        self.holding = False
        self.ex.drive.stop()

    # --- reports ----------------------------------------------------------------------

    def feed_localization(self) -> None:
        ex = self.ex
        frame = ex.hw.take_frame()
        idle_camera = frame is None and not isinstance(self.runner, LegRunner)
        if idle_camera and self._worth_a_look() and ex.localization.expected_tags():
            ex.hw.read_camera()
            frame = ex.hw.take_frame()
            if frame is not None:
                self._last_look = (ex.localization.raw_robot_pose, frame.stamp_s)
        if frame is not None:
            ex.localization.process_frame(frame)

    def _worth_a_look(self) -> bool:
        """Not driving: a new frame only helps once the robot moved, or every second."""
        if self._last_look is None:
            return True
        pose, stamp = self._last_look
        moved = pose.distance_to(self.ex.localization.raw_robot_pose) > IDLE_LOOK_MOVE_M
        return moved or self.ex.hw.now_s() - stamp > IDLE_LOOK_PERIOD_S

    def edge_done_m(self) -> float:
        runner = self.runner
        return runner.edge_done_m() if isinstance(runner, LegRunner) else 0.0

    def mode(self) -> RobotMode:
        if isinstance(self.runner, DockingSequence | UndockingSequence):
            return "docking"
        if self.ex.chair is not None:
            return "towing"
        return "standalone" if isinstance(self.runner, LegRunner) else "idle"

    def phase(self) -> str:
        ex = self.ex
        if self.holding:
            return "holding"
        if isinstance(self.runner, DockingSequence):
            return "docking"
        if isinstance(self.runner, UndockingSequence):
            return "undocking"
        if isinstance(self.runner, Timed):
            return "charging" if self.runner.kind == "charge" else "waiting"
        if ex.chair is not None:
            return "towing"
        if isinstance(self.runner, LegRunner):
            order = ex.order
            docks_ahead = order is not None and any(
                a.action_type == "dock" for n in order.nodes[ex.node_index :] for a in n.actions
            )
            return "to_pickup" if docks_ahead else "returning"
        return "idle"


def station_pose(node: OrderNode) -> Pose2D:
    """The docking pose of a station node (the robot's pose when docked there)."""
    p = node.position
    return Pose2D(p.x_m, p.y_m, p.yaw_rad if p.yaw_rad is not None else 0.0)
