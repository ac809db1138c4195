"""Driving a run of order edges: lane following from one stop to the next.

A run (``run_plan.RunPlan``) is the edges from a node where the robot stands to
the next node where it must stop; the nodes between are transfers. At a
transfer the robot brakes to a stop on the node (within the comfort limits, as
the dispatcher's ETA assumes: ``TRANSFER_TIME_S``), then follows the next lane's
colour with a fresh follower: new waypoints, a new corner latch, so an arc
frozen on the old tape is never driven on.

The lane follower (``robot_agent.lane_follower``) steers in the pose sensor's own
frame O; the run's stop point lives in G (a station, or the pre-dock pose ahead
of a waiting chair). Every tick the distance left to it is measured along the
order's lane with the fiducial-corrected pose and handed to the follower as a
distance still to travel, so a fix moves the stop, not the lane.
A standalone run first lines the robot up with its first lane (a turn in place
so the camera looks along the travel direction).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from protocol.agent_link import Order, OrderEdge
from protocol.geometry import FloatArray, Pose2D, wrap_angle
from protocol.hospital_map import HospitalMap
from protocol.robot import WheelchairModel
from robot_agent.control.hitch import (
    HitchEstimator,
    hitch_from_grip,
    hitched_towing_twist,
    straight_hitch,
)
from robot_agent.control.point_to_pose import PointToPoseController, PoseLimits
from robot_agent.control.swept_arc import path_arc_curvature
from robot_agent.lane_follower import FollowerStep, LaneFollower, PathEnd, StopAfterDistance
from robot_agent.mission.confirmation import NodeCheck
from robot_agent.mission.context import MissionContext
from robot_agent.mission.dock_estimates import GripEstimate
from robot_agent.mission.field_guard import RunGuard
from robot_agent.mission.outcomes import Arrived, Failed
from robot_agent.mission.pivot_guard import PivotGuard
from robot_agent.mission.recovery import RecoveryBudget
from robot_agent.mission.run_plan import TRANSFER_REACH_M, RunPlan
from robot_agent.mission.transfers import Pivot
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.map_colors import map_lane_color
from robot_agent.vision.settings import VisionSettings

RunStatus = Literal["lining_up", "driving", "pivoting", "arrived", "lane_lost"]
STOP_HORIZON_M = 2.5  # [m] along the edge: the stop is handed to the follower within this
SEARCH_TIMEOUT_S = 6.0  # [s] no lane in view this long at the start of a run: lost
LINE_UP_TOLERANCE_RAD = math.radians(8.0)
GUIDE_LENGTH_M = 3.0  # [m] of the order's lane handed to a towing follower that lost it


def lane_prior(hospital: HospitalMap, edge: OrderEdge) -> FloatArray | None:
    """The edge's lane centreline from the map, in the direction of travel (towing
    uses it beyond the camera's view, ``robot_agent/control/lane_prior.py``)."""
    try:
        lane = hospital.lane(edge.lane_id)
    except KeyError:
        return None
    return lane.centreline[:: edge.direction]


def lane_color(hospital: HospitalMap, edge: OrderEdge, vision: VisionSettings) -> LaneColor:
    """The colour to follow on an edge, calibrated from the map's tape RGB against
    every other tape colour of the map (vision/map_colors.py)."""
    try:
        lane = hospital.lane(edge.lane_id)
    except KeyError:
        return LaneColor.named(edge.color)
    return map_lane_color(hospital, lane, vision)


def _hitch_estimator(chair: WheelchairModel, grip: GripEstimate | None) -> HitchEstimator:
    """The tow's hitch estimate, starting from the docking's view of the chair on the pads."""
    prior = (
        straight_hitch(chair.l_v_m)
        if grip is None
        else hitch_from_grip(chair.l_v_m, chair.caster_offset_m, grip.offset_m, grip.chair_yaw_rad)
    )
    return HitchEstimator(prior, caster_offset_m=chair.caster_offset_m)


class RunDriver:
    """Follows edges ``first_edge`` .. up to the run's end node, stopping at ``stop_g``."""

    def __init__(
        self,
        ctx: MissionContext,
        order: Order,
        first_edge: int,
        *,
        stop_g: tuple[float, float],
        chair: WheelchairModel | None = None,
        grip: GripEstimate | None = None,
    ) -> None:
        """``chair``: towing, the model on the pads; ``grip``: the docking's estimate of
        it (the prior of the hitch estimate, control/hitch.py), None: gripped straight."""
        self.order = order
        self.edge_index = first_edge
        self.plan = RunPlan(order, first_edge, stop_g=stop_g, hospital=ctx.hospital)
        self._ctx = ctx
        self._chair = chair
        self._approach_since_s = ctx.hardware.now_s()  # the current edge's start: its approach
        self.arrival: NodeCheck | None = None  # the end node's check, once arrived
        self.hitch = None if chair is None else _hitch_estimator(chair, grip)
        self.status: RunStatus = "driving" if chair is not None else "lining_up"
        self.follower: LaneFollower | None = None
        self.last_step: FollowerStep | None = None  # the follower's latest tick, for logs
        self.speed_mps = 0.0
        self.lane_losses = 0
        self._search_s = 0.0
        self._recoveries = RecoveryBudget()
        self._pivot = Pivot()
        self._pivot_guard: PivotGuard | None = None  # the field of the pivot under way
        limits = dataclasses.replace(
            PoseLimits.from_settings(ctx.agent),
            position_tolerance_m=0.03,
            yaw_tolerance_rad=math.radians(2.0),
        )
        self._line_up = PointToPoseController(limits)
        self._guard = RunGuard(ctx, chair)  # the protective field's hold on this run
        if self.status == "driving":
            self._start_follower()

    @property
    def towing(self) -> bool:
        return self._chair is not None

    # --- where the run stands ---------------------------------------------------------

    @property
    def edge(self) -> OrderEdge:
        return self.order.edges[self.edge_index]

    @property
    def end_node(self) -> int:
        return self.plan.end_node

    def reference_xy(self) -> tuple[float, float]:
        """The steered point in G: the chair's axle when towing, else the robot centre."""
        pose = self._ctx.localization.robot_pose
        if self.hitch is not None:
            pose = pose.compose(self.hitch.r_t_w)
        return pose.x_m, pose.y_m

    def edge_done_m(self) -> float:
        return self.plan.path(self.edge_index).progress_m(self.reference_xy())

    def cross_track_m(self) -> float:
        return self.plan.path(self.edge_index).cross_track_m(self.reference_xy())

    # --- driving ----------------------------------------------------------------------

    def stop_within(self, distance_m: float) -> None:
        """Stop ``distance_m`` ahead on the current edge (a cancel with a patient on board)."""
        self.plan.cut_short(self.edge_index, self.reference_xy(), distance_m)

    def restart(self) -> None:
        """After an external stop (pause, e-stop, watchdog): plan again from standstill."""
        self._line_up.reset()
        if self.follower is not None:
            self._start_follower()

    def step(self, dt_s: float) -> Arrived | Failed | None:
        """One control period; Arrived at the end node, or Failed once the lane is lost
        for good (every tick from then on: the caller ends the run)."""
        if self.status == "lining_up":
            self._step_line_up(dt_s)
        elif self.status == "driving":
            self._step_follow(dt_s)
        elif self.status == "pivoting":
            self._step_pivot(dt_s)
        if self.status == "arrived":
            arrival = self.arrival
            return Arrived(self.end_node, arrival.tag_id if arrival is not None else None)
        if self.status == "lane_lost":
            return self._lane_lost()
        return None

    def _lane_lost(self) -> Failed:
        edge, pose = self.edge, self._ctx.localization.robot_pose
        reason = (
            f"lane {edge.color} ({edge.lane_id}) lost on edge {edge.edge_id} at "
            f"({pose.x_m:.2f}, {pose.y_m:.2f}): no tape in view"
        )
        return Failed("lane_lost", reason, fatal_code="lane_lost")

    def _step_line_up(self, dt_s: float) -> None:
        pose = self._ctx.localization.robot_pose
        path = self.plan.path(self.edge_index)
        s = path.progress_m((pose.x_m, pose.y_m))
        heading = path.heading_at(min(s + 0.05, path.length_m))
        x, y = path.point_at(s)
        out = self._line_up.step(pose, Pose2D(x, y, heading), dt_s)
        if out.reached or (
            abs(out.yaw_error_rad) < LINE_UP_TOLERANCE_RAD and out.distance_m < 0.05
        ):
            self._ctx.drive.stop()
            self.status = "driving"
            self._start_follower()
        else:
            self._ctx.drive.twist(out.twist)

    def _start_follower(self) -> None:
        ctx = self._ctx
        ctx.perception.reset()
        self.follower = LaneFollower(
            ctx.hardware,
            ctx.robot,
            lane_color(ctx.hospital, self.edge, ctx.vision),
            mode=self.edge.drive_mode,
            wheelchair=self._chair,
            settings=ctx.agent,
            perception=ctx.perception,
            lane_prior_g=self._prior_in_odom(),
            hitch=self.hitch,
            corner_radius_m=ctx.vision.r_arc_m,
        )
        if self.hitch is not None:
            self.hitch.restart()  # the pose may have jumped (a restart after a pause)
        self._search_s = 0.0
        self._update_stop()

    def _prior_in_odom(self) -> FloatArray | None:
        """The map's lane for the follower, in ITS frame: the pose sensor's frame O."""
        prior = lane_prior(self._ctx.hospital, self.edge)
        return None if prior is None else self._ctx.localization.g_T_o.inverse().apply(prior)

    def _step_follow(self, dt_s: float) -> None:
        follower = self.follower
        assert follower is not None
        travelled = self.last_step.travelled_m if self.last_step is not None else 0.0
        braking = -self.last_step.tracker.accel_mps2 if self.last_step is not None else 0.0
        curvature = self._driven_curvature()
        ruling = self._guard.rule(
            dt_s,
            follower,
            speed_mps=self.speed_mps,
            braking_mps2=braking,
            travelled_m=travelled,
            to_stop_m=max(self._to_edge_stop_m(), 0.0),
            curvature_per_m=curvature,
        )
        if ruling is not None:  # braking hard: the field has the wheels this tick
            self.speed_mps = ruling
            return
        self._update_stop()
        step = follower.tick()
        self.last_step = step
        self.speed_mps = abs(float(step.tracker.command.speed_mps))
        if self._guard.binds:
            return  # stopping or held for an obstacle: not the lane's end, nor a lost lane
        obs = follower.last_observation
        self._recoveries.track(
            travelled_m=step.travelled_m,
            tracking=step.status == "tracking",
            lane_in_view=obs is not None and obs.lane_found,
        )
        at_end = step.status == "stopped" or (
            follower.done
            and step.status == "lane_lost"
            # the tape may simply end at the stop (a station or transfer at a lane's end)
            and abs(self._to_edge_stop_m()) <= self._end_tolerance_m()
        )
        if at_end:
            self._end_edge()
        elif follower.done and step.status == "lane_lost":
            self._lost()
        elif step.status == "searching":
            self._search_s += dt_s
            if self._search_s > SEARCH_TIMEOUT_S:
                self._lost()

    def _driven_curvature(self) -> float:
        """The curvature the protective field's corridor bends along: the arc that takes
        the robot along the path it follows (control/swept_arc.py), else (no path ahead
        yet) the one it commands."""
        step = self.last_step
        if step is None:
            return 0.0
        follower = self.follower
        guard = self._ctx.guard
        if follower is not None and guard is not None:
            front = self._ctx.robot.drive.body_length_m / 2.0
            kappa = path_arc_curvature(
                follower.tracker.waypoints_g,
                step.robot_pose,
                from_m=front,
                to_m=front + guard.s.look_ahead_m,
            )
            if kappa is not None:
                return kappa
        command = step.tracker.command
        return float(command.yaw_rate_radps) / max(abs(float(command.speed_mps)), 0.1)

    def _end_edge(self) -> None:
        """At the current edge's stop: arrived, or on to the next lane (towing into a
        lane that turns away: pivot first)."""
        check = self._reached(self.edge_index + 1)
        if self.plan.is_last(self.edge_index):
            self.arrival = check
            self.status = "arrived"
        elif self._chair is not None and self.plan.turns_away(self.edge_index):
            self.follower = None
            self.status = "pivoting"
        else:
            self._transfer()

    def _reached(self, node_index: int) -> NodeCheck | None:
        """The node at the current edge's end is reached: was a tag near it seen?"""
        if self.plan.off_node:
            return None  # a safe-point stop short of the node reaches none
        node = self.order.nodes[node_index]
        since_s, now_s = self._approach_since_s, self._ctx.hardware.now_s()
        return self._ctx.confirmer.reached(node, since_s=since_s, t_s=now_s)

    def _step_pivot(self, dt_s: float) -> None:
        """Towing: turn the chair on the spot about its main axle to face the next lane.

        c_w = (0, omega_w) gives xdot_R = A c_w = (0, l_v omega_w, omega_w): the robot
        swings around the axle, the chair's wheels roll in opposite directions, nobody
        slides (omega_w: ``transfers.Pivot``).
        """
        assert self._chair is not None
        path = self.plan.path(self.edge_index + 1)
        heading = path.heading_at(min(0.3, path.length_m))
        hitch = self.hitch.r_t_w if self.hitch is not None else straight_hitch(self._chair.l_v_m)
        error = wrap_angle(heading - self._ctx.localization.robot_pose.yaw_rad - hitch.yaw_rad)
        if self._pivot_guard is None:
            self._pivot_guard = PivotGuard(self._ctx, math.hypot(hitch.x_m, hitch.y_m))
        sign = self._pivot.turning(error)
        free = self._pivot_guard.free_rad(self._pivot.omega_radps, sign, sign * error, dt_s)
        omega = self._pivot.step(error, dt_s, free_rad=free)
        if omega is None:
            self._pivot_guard = None
            self._ctx.drive.stop()
            self._transfer()
            return
        # Eq. (1) of control/hitch.py with v_w = 0: the robot swings about the chair's axle
        self._ctx.drive.twist(hitched_towing_twist(0.0, omega, hitch))

    def _transfer(self) -> None:
        """On to the next lane's colour, from standstill."""
        self.edge_index += 1
        self._approach_since_s = self._ctx.hardware.now_s()
        self._recoveries.reset()
        if self._chair is None:  # standalone: face the new lane first
            self.follower = None
            self._line_up.reset()
            self.status = "lining_up"
        else:
            self.status = "driving"
            self._start_follower()

    def _lost(self) -> None:
        """Waypoints used up: near a transfer, take the next lane (it runs alongside);
        else look again from standstill (fresh perception and corner latch; standalone,
        first lined up with the edge's lane from the order) before giving up; reported
        as lane_lost only if that fails ``MAX_RECOVERIES`` times in a row (mission/recovery.py)."""
        near_transfer = self.edge_index < self.plan.end_node - 1 and (
            abs(self._to_edge_stop_m()) <= TRANSFER_REACH_M
        )
        if near_transfer:
            self._end_edge()  # a towed chair still pivots onto a lane that turns away
            return
        self.lane_losses += 1
        if not self._recoveries.spend():
            self.status = "lane_lost"
            return
        if self._chair is None:  # standalone: turn to face the lane the map says is here
            self.follower = None
            self._line_up.reset()
            self.status = "lining_up"
        else:  # towing: follow the order's lane on the corrected pose until it is in view
            self._start_follower()
            self._guide_from_map()

    def _guide_from_map(self) -> None:
        """Hand the follower the order's lane ahead of the chair (in its frame O): a towed
        chair cannot turn on the spot to look for the tape, and past a corner rounded
        too wide the tape is beside the camera's view, not in it."""
        follower = self.follower
        if follower is None:
            return
        path = self.plan.path(self.edge_index)
        here = path.progress_m(self.reference_xy())
        s = np.arange(max(0.0, here - 0.2), min(path.length_m, here + GUIDE_LENGTH_M), 0.1)
        if len(s) < 2:
            return
        points = np.array([path.point_at(float(v)) for v in s])
        follower.guide(self._ctx.localization.g_T_o.inverse().apply(points))

    def _end_tolerance_m(self) -> float:
        arrive_m = self._ctx.settings.arrive_tolerance_m
        return self.plan.end_tolerance_m(self.edge_index, towing=self.towing, arrive_m=arrive_m)

    def _to_edge_stop_m(self) -> float:
        return self.plan.to_stop_m(self.edge_index, self.reference_xy())

    def _update_stop(self) -> None:
        follower = self.follower
        if follower is None:
            return
        stop: StopAfterDistance | None = None
        # The distance left is measured here, along the order's lane in G with the
        # fiducial-corrected pose, and handed over as "stop after this much more travel"
        # (the follower's wheel odometry). A point would be projected onto the waypoints
        # the follower holds, which may start ahead of the steered point or, far away,
        # land on a corner's other leg. Only within STOP_HORIZON_M: the plan needs no more.
        remaining = self._to_edge_stop_m()
        travelled = self.last_step.travelled_m if self.last_step is not None else 0.0
        if remaining <= STOP_HORIZON_M:
            stop = StopAfterDistance(travelled + max(0.0, remaining))
        follower.stop = self._guard.limit(stop, remaining_m=remaining, travelled_m=travelled)
        follower.path_end = self._path_end_in_odom()

    def _path_end_in_odom(self) -> PathEnd | None:
        """A transfer onto a lane that turns away where the old tape turns a corner too:
        the followed path ends on the node (the follower's frame O), so the corner is not
        rounded off by a virtual arc that leaves the chair off the node, facing along the
        old tape's exit; the turn onto the new lane happens on the node."""
        end_g = self.plan.corner_end_g(self.edge_index)
        if end_g is None:
            return None
        end = self._ctx.localization.g_T_o.inverse().compose(end_g)
        return PathEnd(end.x_m, end.y_m, end.yaw_rad)
