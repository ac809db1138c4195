"""Around a waiting chair: an approach from behind it ends short and sidesteps past it.

The pre-dock pose is ``dock_approach_m`` ahead of the docking pose along the
station's yaw psi, and the waiting chair stands behind the docking pose. A run
whose last edge arrives travelling along psi (h . t > 0, with h = (cos psi,
sin psi) and t the lane direction at the station) would drive over the chair on
its way there. Such a run stops instead ``short_m`` behind the docking pose,
clear of the largest catalog chair, and a holonomic detour (heading held at psi,
the camera looking along the lane) goes round it, in the station frame S:

    (-short_m, 0) -> (-short_m, +-side_m) -> (a, +-side_m)      a = dock_approach_m

from where the docking's own alignment is a sideways move onto the pre-dock
pose (a, 0). ``short_m`` and ``side_m`` are the chair's extent behind and beside
its axle plus half the robot body plus ``CLEARANCE_M``. The side is the one
whose waypoints stay on the floor, left first.
"""

from __future__ import annotations

import dataclasses
import math

from protocol.agent_link import Order, OrderNode
from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec, WheelchairModel
from robot_agent.control.point_to_pose import PointToPoseController, PoseLimits
from robot_agent.mission.context import MotionContext
from robot_agent.mission.edge_path import EdgePath
from robot_agent.mission.outcomes import ActionDone, Failed

CLEARANCE_M = 0.25  # [m] free space kept between the robot body and the chair
TYRE_M = 0.04  # [m] main wheel tyre width beyond the track
WAYPOINT_TOLERANCE_M = 0.03  # [m] the detour's corners need no docking precision
FLOOR_MARGIN_M = 0.4  # [m] detour waypoints keep this far inside the floor


def approaches_from_behind(order: Order, end_index: int) -> bool:
    """True if the run ending at station node ``end_index`` arrives along its yaw."""
    node = order.nodes[end_index]
    if end_index == 0 or node.position.yaw_rad is None:
        return False
    path = EdgePath.of(order.edges[end_index - 1], order.nodes[end_index - 1], node)
    return math.cos(node.position.yaw_rad - path.heading_at(path.length_m)) > 0.0  # h . t


def chair_clearances(robot: RobotSpec, chair: WheelchairModel | None) -> tuple[float, float]:
    """(short_m, side_m) of the module docstring for ``chair`` (None: every catalog model)."""
    models = [chair] if chair is not None else list(WHEELCHAIR_CATALOG.values())
    behind = max(m.l_v_m + m.main_wheel_radius_m for m in models)
    beside = max(max(m.main_wheel_track_m / 2 + TYRE_M, m.seat_width_m / 2) for m in models)
    body = robot.drive
    return (
        behind + body.body_length_m / 2 + CLEARANCE_M,
        beside + body.body_width_m / 2 + CLEARANCE_M,
    )


def short_stop(node: OrderNode, robot: RobotSpec, chair: WheelchairModel | None) -> Pose2D:
    """Where a run arriving from behind the chair stops (G)."""
    short_m, _ = chair_clearances(robot, chair)
    return _station(node).compose(Pose2D(-short_m, 0.0, 0.0))


def detour_waypoints(
    node: OrderNode,
    robot: RobotSpec,
    chair: WheelchairModel | None,
    *,
    approach_m: float,
    floor_size_m: tuple[float, float],
) -> list[Pose2D]:
    """The detour's corners in G, heading the station's yaw (module docstring)."""
    station = _station(node)
    short_m, side_m = chair_clearances(robot, chair)
    for side in (side_m, -side_m):
        corners = [(-short_m, side), (approach_m, side)]
        poses = [station.compose(Pose2D(x, y, 0.0)) for x, y in corners]
        if all(_on_floor(p, floor_size_m) for p in poses):
            return poses
    return [station.compose(Pose2D(x, side_m, 0.0)) for x in (-short_m, approach_m)]


def _station(node: OrderNode) -> Pose2D:
    p = node.position
    return Pose2D(p.x_m, p.y_m, p.yaw_rad or 0.0)


def _on_floor(pose: Pose2D, size_m: tuple[float, float]) -> bool:
    m = FLOOR_MARGIN_M
    return m <= pose.x_m <= size_m[0] - m and m <= pose.y_m <= size_m[1] - m


class ChairDetour:
    """Holonomic point-to-pose moves through the detour's corners; ``step`` per tick."""

    def __init__(self, ctx: MotionContext, waypoints: list[Pose2D]) -> None:
        """Each corner must be reached within ``dock_move_timeout_s``, as a docking move."""
        limits = dataclasses.replace(
            PoseLimits.from_settings(ctx.agent),
            position_tolerance_m=WAYPOINT_TOLERANCE_M,
            yaw_tolerance_rad=0.05,
        )
        self._mover = PointToPoseController(limits)
        self._drive = ctx.drive
        self.waypoints = waypoints
        self.index = 0
        self.timeout_s = ctx.settings.dock_move_timeout_s
        self._timer_s = 0.0

    @property
    def done(self) -> bool:
        return self.index >= len(self.waypoints)

    def restart(self) -> None:
        """After a pause or a watchdog stop: plan the current move again from rest."""
        self._mover.reset()

    def step(self, pose: Pose2D, dt_s: float) -> ActionDone | Failed | None:
        """One tick toward the current corner; ActionDone once past the last one (the
        docking follows), Failed if a corner is out of reach."""
        if self.done:
            return ActionDone()
        self._timer_s += dt_s
        if self._timer_s > self.timeout_s:
            self._drive.stop()
            return Failed("dock_failed", self._reason())
        out = self._mover.step(pose, self.waypoints[self.index], dt_s)
        if out.reached:
            self.index += 1
            self._timer_s = 0.0
            if self.done:
                self._drive.stop()
                return ActionDone()
        self._drive.twist(out.twist)
        return None

    def _reason(self) -> str:
        goal = self.waypoints[min(self.index, len(self.waypoints) - 1)]
        return (
            f"could not go round the waiting chair: corner {self.index + 1} of "
            f"{len(self.waypoints)} at ({goal.x_m:.2f}, {goal.y_m:.2f}) not reached in "
            f"{self.timeout_s:.0f} s"
        )
