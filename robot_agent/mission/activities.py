"""What the executor is doing right now: a run of edges, a node action, or nothing.

``Activities`` holds the current activity (``RunDriver``, ``ChairDetour``,
``DockingSequence``, ``UndockingSequence``, a charge or a timed stop) and the
queue of the current node's actions, and steps it. It reads the robot through
the executor's ``MissionContext`` and reports how an activity ended as an
outcome (``outcomes.py``): the executor owns the states, the events and the
chair on board. It also feeds camera frames to the fiducial localisation: the
lane follower's own frames while driving, otherwise a frame read only when a
tag is expected in view.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from protocol.agent_link import NodeAction, Order, OrderNode
from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, WheelchairModel
from robot_agent.mission.context import MissionContext
from robot_agent.mission.detour import (
    ChairDetour,
    approaches_from_behind,
    detour_waypoints,
    short_stop,
)
from robot_agent.mission.dock_estimates import GripEstimate
from robot_agent.mission.docking import DockingSequence, DockPhase
from robot_agent.mission.edge_run import RunDriver
from robot_agent.mission.outcomes import ActionDone, Failed, NeedsStaff, Outcome
from robot_agent.mission.run_plan import run_end
from robot_agent.mission.undocking import UndockingSequence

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


Activity = RunDriver | ChairDetour | DockingSequence | UndockingSequence | Timed


class Activities:
    """The current activity and the current node's actions still to do."""

    def __init__(self, ctx: MissionContext) -> None:
        self.ctx = ctx
        self.current: Activity | None = None
        self.node: NodeWork | None = None
        self.holding = False  # stopping at a safe point: the run's end no longer matters
        self._last_look: tuple[Pose2D, float] | None = None
        self._detour_at: str | None = None  # dock node reached from behind its chair

    @property
    def run(self) -> RunDriver | None:
        """The run of edges being driven, if that is the current activity."""
        return self.current if isinstance(self.current, RunDriver) else None

    # --- starting things ----------------------------------------------------------------

    def begin_node(self, node: OrderNode) -> None:
        """At ``node``: its actions are next, in order (``start_next``)."""
        self.node = NodeWork(node)
        self.current = None

    def start_next(self) -> NodeAction | None:
        """Start the node's next action and return it; None once there is none left."""
        work = self.node
        assert work is not None
        if not work.queue:
            self.current = None
            return None
        action = work.queue.popleft()
        if action.action_type == "dock":
            if self._detour_at == work.node.node_id:
                self._detour_at = None
                self.current = self._detour(work.node, action)
                work.queue.appendleft(action)  # the docking itself once round the chair
            else:
                self.current = DockingSequence(
                    self.ctx, station_pose(work.node), wheelchair_model=action.wheelchair_model
                )
        elif action.action_type == "undock":
            self.current = UndockingSequence(self.ctx)
        elif action.action_type == "charge":
            self.current = Timed("charge", float("inf"))
        else:
            self.current = Timed("stop", action.duration_s)
        return action

    def _detour(self, node: OrderNode, action: NodeAction) -> ChairDetour:
        ctx = self.ctx
        chair = WHEELCHAIR_CATALOG.get(action.wheelchair_model or "")
        corners = detour_waypoints(node, ctx.robot, chair, approach_m=ctx.settings.dock_approach_m,
                                   floor_size_m=ctx.hospital.floor.size_m)  # fmt: skip
        return ChairDetour(ctx, corners)

    def start_run(
        self,
        order: Order,
        first_edge: int,
        *,
        chair: WheelchairModel | None,
        grip: GripEstimate | None,
    ) -> None:
        """Drive the run of edges from node ``first_edge``; ``chair``: the one towed."""
        end = order.nodes[run_end(order, first_edge)]
        stop_g = self._stop_point(order, end, chair)
        self.current = RunDriver(self.ctx, order, first_edge, stop_g=stop_g, chair=chair, grip=grip)

    def _stop_point(
        self, order: Order, node: OrderNode, chair: WheelchairModel | None
    ) -> tuple[float, float]:
        """Where the steered point must stop at a run's end node (G)."""
        if node.kind != "station":
            return node.position.x_m, node.position.y_m
        pose = station_pose(node)
        dock = next((a for a in node.actions if a.action_type == "dock"), None)
        index = next((i for i, n in enumerate(order.nodes) if n is node), -1)
        if dock is not None and approaches_from_behind(order, index):
            # along the station's yaw the chair is in the way: stop short, go round it
            self._detour_at = node.node_id
            waiting = WHEELCHAIR_CATALOG.get(dock.wheelchair_model or "")
            short = short_stop(node, self.ctx.robot, waiting)
            return short.x_m, short.y_m
        if dock is not None:  # where the docking starts: facing the chair to measure it
            s = self.ctx.settings
            ahead = s.dock_look_m if s.dock_measure_chair else s.dock_approach_m
            pose = pose.compose(Pose2D(ahead, 0.0, 0.0))
        elif chair is not None:
            pose = pose.compose(Pose2D(-chair.l_v_m, 0.0, 0.0))  # the chair's axle
        return pose.x_m, pose.y_m

    # --- stepping ---------------------------------------------------------------------

    def step(self, dt_s: float) -> Outcome | None:
        """One control period of the current activity; how it ended, on the tick it does
        (the activity is then over; a NeedsStaff docking goes on), else None."""
        current = self.current
        outcome: Outcome | None = None
        if isinstance(current, RunDriver):
            outcome = self._step_run(current, dt_s)
        elif isinstance(current, Timed):
            outcome = self._step_timed(current, dt_s)
        elif current is not None:  # a move to a pose: a detour, docking or undocking
            outcome = current.step(self.ctx.localization.robot_pose, dt_s)
        if outcome is not None and not isinstance(outcome, NeedsStaff):
            self.current = None
        return outcome

    def _step_run(self, run: RunDriver, dt_s: float) -> Outcome | None:
        outcome = run.step(dt_s)
        if self.holding:
            return None  # stopping (or stopped) at a safe point: nothing else happens
        if run.towing:
            lost = self._coupling_lost()
            if lost is not None:
                return lost
        return outcome

    def _coupling_lost(self) -> Failed | None:
        """Towing: the casters must stay gripped on the pads behind the closed stopper."""
        dock = self.ctx.hardware.read_dock()
        grip = min(dock.left_load_n, dock.right_load_n)
        if dock.stopper_closed and grip > self.ctx.settings.dock_contact_load_n:
            return None
        reason = (
            f"the casters left the pads while towing (stopper "
            f"{'closed' if dock.stopper_closed else 'open'}, loads {dock.left_load_n:.0f} / "
            f"{dock.right_load_n:.0f} N): stopped, the wheelchair needs staff"
        )
        return Failed("coupling_fault", reason, fatal_code="coupling_fault")

    def _step_timed(self, timed: Timed, dt_s: float) -> ActionDone | None:
        self.ctx.drive.stop()
        if timed.kind == "charge":
            battery = self.ctx.hardware.read_battery()
            full = battery.state_of_charge >= self.ctx.settings.charge_full_soc
            return ActionDone() if full else None
        timed.remaining_s -= dt_s
        return ActionDone() if timed.remaining_s <= 0.0 else None

    # --- interruptions ----------------------------------------------------------------

    def suspend(self) -> None:
        if isinstance(self.current, DockingSequence) and self.current.phase is DockPhase.EXPAND:
            self.ctx.hardware.command_expander("hold")

    def restart(self) -> None:
        current = self.current
        if isinstance(current, RunDriver | ChairDetour):
            current.restart()
        elif isinstance(current, DockingSequence):
            current.resume()

    def retry_docking(self) -> bool:
        """Staff moved the chair: a docking waiting for them measures again; True if one was."""
        current = self.current
        return isinstance(current, DockingSequence) and current.retry()

    def stop_at_safe_point(self) -> None:
        """Cancel with a patient: brake to a stop clear of nodes; stay docked."""
        self.holding = True
        current = self.current
        if isinstance(current, RunDriver):
            current.stop_within(SAFE_STOP_M)
        else:
            if isinstance(current, DockingSequence) and not current.done:
                current.abort("cancelled with the chair on the deck: pads released")
            self.current = None
            self.ctx.drive.stop()

    def abort_current(self, reason: str) -> None:
        current = self.current
        if isinstance(current, DockingSequence) and not current.done:
            current.abort(reason)
        self.current = None
        self.holding = False
        self.ctx.drive.stop()

    # --- the camera between runs ----------------------------------------------------------

    def feed_localization(self) -> None:
        ctx = self.ctx
        frame = ctx.hardware.take_frame()
        idle_camera = frame is None and not isinstance(self.current, RunDriver)
        if idle_camera and self._worth_a_look() and ctx.localization.expected_tags():
            ctx.hardware.read_camera()
            frame = ctx.hardware.take_frame()
            if frame is not None:
                self._last_look = (ctx.localization.raw_robot_pose, frame.stamp_s)
        if frame is not None:
            ctx.localization.process_frame(frame)

    def _worth_a_look(self) -> bool:
        """Not driving: a new frame only helps once the robot moved, or every second."""
        if self._last_look is None:
            return True
        pose, stamp = self._last_look
        moved = pose.distance_to(self.ctx.localization.raw_robot_pose) > IDLE_LOOK_MOVE_M
        return moved or self.ctx.hardware.now_s() - stamp > IDLE_LOOK_PERIOD_S


def station_pose(node: OrderNode) -> Pose2D:
    """The docking pose of a station node (the robot's pose when docked there)."""
    p = node.position
    return Pose2D(p.x_m, p.y_m, p.yaw_rad if p.yaw_rad is not None else 0.0)
