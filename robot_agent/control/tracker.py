"""One lane-tracking step for any controller: waypoints, speed, limits, allocation, wheels.

The shared pipeline behind every ``Controller`` (paper Algorithm 1's inner loop):

1. advance the waypoint index by the paper's rule (``progress``) and, for
   steering, past waypoints closer than ``advance_lookahead_m`` (``target``);
2. plan the speed: curvature and wheel-speed limits at the waypoints ahead
   (``AgentSettings.speed_profile``; without it the paper's constant v_w), a
   stop at the last waypoint (never drive past what the camera has seen) and at
   an optional stop distance, S-curves within the jerk limit (speed_profile.py);
3. let the controller steer at that speed;
4. apply the same limits to every controller: |omega| <= omega_max,
   |v_w omega_w| <= a_lat_max when towing, and the yaw-acceleration limit
   (with |v_w domega_w/dt| <= j_max when towing: the seat's lateral jerk);
5. allocate (towing: xdot_R = A c_w; standalone: the course and yaw rate),
   convert to wheel speeds and saturate uniformly (mecanum.py).

When every waypoint has been used (or the visual servo sees no lane) the robot
stops and the status is ``lane_lost`` until new waypoints arrive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from protocol.robot import MecanumSpec
from robot_agent.control.blended_stanley import advance_index, lookahead_index, waypoint_passed
from robot_agent.control.controllers import make_controller
from robot_agent.control.hitch import hitched_towing_twist, straight_hitch
from robot_agent.control.image_line import SeenLine, axle_errors
from robot_agent.control.interface import (
    ChassisCommand,
    Controller,
    DriveMode,
    LaneObservation,
    TrackingState,
    TrackingTarget,
)
from robot_agent.control.limits import limit_yaw_rate, shape_course
from robot_agent.control.mecanum import saturate_twist
from robot_agent.control.path_preview import path_frame, path_heading, preview_yaw_rate
from robot_agent.control.speed_profile import (
    SpeedPlanner,
    SpeedStep,
    curvature_speed_limit,
    lane_curvature,
    towing_wheel_speed_limit,
    waypoint_limits,
)
from robot_agent.settings import AgentSettings

STRAIGHT_AHEAD_M = 1.5  # [m] of path ahead that must be straight (axle to the view)
TIGHT_WINDOW = 6  # waypoints past the progress index checked for a tight arc
# the image's line steers only where the path says the same, within (drift left over
# between frames is millimetres; a path beside the tape, a transfer, is more)
LINE_AGREEMENT_M = 0.03  # [m] of the axle's cross-track
LINE_AGREEMENT_RAD = 0.05  # [rad] of its heading error
TrackerStatus = Literal["tracking", "stopping", "stopped", "lane_lost"]


@dataclass(frozen=True, slots=True)
class TrackerOutput:
    """Everything one step decided, for the drive and for the logs."""

    wheel_radps: FloatArray  # (4,) FL, FR, RL, RR
    twist: FloatArray  # (3,) body twist in R after every limit
    command: ChassisCommand  # after the shared limits (speed and yaw rate as driven)
    status: TrackerStatus
    target_index: int
    progress_index: int
    accel_mps2: float
    lateral_accel_mps2: float  # seat: v_w omega_w + d domega_w/dt (towing), 0 standalone
    saturation_scale: float


class LaneTracker:
    """Holds the waypoints, the indices and the speed state between control steps."""

    def __init__(
        self,
        controller: Controller,
        settings: AgentSettings,
        *,
        mode: DriveMode,
        drive: MecanumSpec,
        l_v_m: float = 0.0,
        seat_offset_m: float = 0.0,
        schedule: bool = False,
    ) -> None:
        """``schedule``: towing, steer on the image's line on straights
        (``image_line_on_straights``), hand the steering to ``tight_arc_controller`` on
        tight arcs and to ``corner_controller`` on corners; False: ``controller`` alone,
        everywhere."""
        if mode == "towing" and l_v_m <= 0.0:
            raise ValueError(f"towing needs the chair's l_v_m > 0, got {l_v_m}")
        self.controller = controller
        self.mode: DriveMode = mode
        self._schedule = schedule and mode == "towing" and controller.uses_waypoints
        tight = settings.tight_arc_controller if self._schedule else None
        self._tight_law = (
            make_controller(tight, settings)
            if tight is not None and tight != controller.name
            else None
        )
        corner = settings.corner_controller if mode == "towing" else None
        self._corner_law = (
            make_controller(corner, settings)
            if schedule and corner is not None and corner != controller.name
            else None
        )
        self._s = settings
        self._drive = drive
        self._l_v = l_v_m
        self._seat_m = seat_offset_m
        self._hitch = straight_hitch(l_v_m)  # R_T_W of the gripped chair (towing)
        self._planner = SpeedPlanner(
            accel_max_mps2=settings.accel_long_max_mps2,
            jerk_max_mps3=settings.jerk_max_mps3,
            brake_plan_fraction=settings.brake_plan_fraction,
            stop_tolerance_m=settings.stop_tolerance_m,
        )
        self._waypoints = np.zeros((0, 2))
        self._yaws = np.zeros(0)
        self._kappa = np.zeros(0)
        self._limits = np.zeros(0)  # speed limit at each waypoint (curvature, wheels)
        # _constraints' terms for the waypoints from the progress index on (that index first)
        self._ahead: tuple[int, FloatArray, FloatArray, FloatArray, float] | None = None
        self._progress = 0
        self._target = 0
        self._omega = 0.0
        self._omega_rate = 0.0
        self._course_g: float | None = None  # shaped direction of travel in G (standalone)
        self._course_rate = 0.0
        self._demand_cap_mps = math.inf
        self._straight: tuple[tuple[int, int], bool] | None = None  # (path, index) -> straight

    @property
    def waypoints_g(self) -> FloatArray:
        return self._waypoints

    @property
    def lane_yaw_rad(self) -> FloatArray:
        return self._yaws

    @property
    def speed_mps(self) -> float:
        return self._planner.speed_mps

    @property
    def hitch(self) -> Pose2D:
        """R_T_W the towing allocation assumes (control/hitch.py); straight by default."""
        return self._hitch

    def halt(self) -> None:
        """The wheels were braked to rest outside the plan (a protective stop): plan on
        from standstill."""
        self._planner.reset(0.0)
        self._omega = self._omega_rate = 0.0

    def set_hitch(self, r_t_w: Pose2D) -> None:
        """Where the chair sits on the pads (a crooked grip: ``HitchEstimator``)."""
        self._hitch = r_t_w

    def set_waypoints(self, waypoints_g: FloatArray, lane_yaw_rad: FloatArray) -> None:
        """A new waypoint list (a fresh image): Algorithm 1 restarts at its first point."""
        pts = np.asarray(waypoints_g, dtype=np.float64).reshape(-1, 2)
        yaws = np.asarray(lane_yaw_rad, dtype=np.float64).reshape(-1)
        if len(yaws) != len(pts):
            raise ValueError(f"{len(pts)} waypoints but {len(yaws)} lane directions")
        self._waypoints, self._yaws = pts, yaws
        self._kappa = lane_curvature(pts, yaws)
        self._limits = self._curvature_limits(self._kappa)
        self._ahead = None
        self._progress = self._target = 0

    def step(
        self,
        state: TrackingState,
        dt_s: float,
        *,
        lane: LaneObservation | None = None,
        stop_distance_m: float | None = None,
        at_corner: bool = False,
        seen_line: SeenLine | None = None,
    ) -> TrackerOutput:
        """One control step from the estimated state; ``stop_distance_m`` along the path;
        ``at_corner``: the reference point is on a taped corner's rounding (the settings'
        ``corner_controller`` steers there, with the default law); ``seen_line``: the
        straight tape the newest frame shows, in R now (image_line.py)."""
        if state.mode != self.mode:
            raise ValueError(f"tracker is in {self.mode} mode but the state is {state.mode}")
        lost = self._update_indices(state) if self.controller.uses_waypoints else lane is None
        distances, speeds = ([], []) if lost else self._constraints(state)
        if stop_distance_m is not None:
            distances.append(stop_distance_m)
            speeds.append(0.0)
        cruise = 0.0 if lost else min(self._cruise_speed(), self._demand_cap_mps)
        plan = self._planner.step_at(distances, speeds, cruise, dt_s)
        if lost or (plan.speed_mps == 0.0 and self._stop_reached(stop_distance_m)):
            raw = ChassisCommand(plan.speed_mps, 0.0)
        else:
            target = TrackingTarget(
                self._waypoints,
                self._yaws,
                min(self._target, len(self._waypoints) - 1),
                plan.speed_mps,
                lane,
            )
            raw = (
                self._corner_law.compute(state, target, dt_s)
                if at_corner and self._corner_law is not None
                else self._steer(state, target, dt_s, seen_line)
            )
        return self._drive_command(
            raw,
            plan.accel_mps2,
            dt_s,
            self._status(lost, plan, stop_distance_m),
            state.robot_pose.yaw_rad,
        )

    def _steer(
        self,
        state: TrackingState,
        target: TrackingTarget,
        dt_s: float,
        seen_line: SeenLine | None,
    ) -> ChassisCommand:
        """The controller's command; towing on a straight tape in view with
        ``image_line_on_straights``, the path law on the line the image measures
        (image_line.py): it steers from the tape seen now, without the pose sensor's
        read-out noise and drift."""
        if self._schedule and self._s.image_line_on_straights and seen_line is not None:
            command = self._steer_on_line(state, target, seen_line)
            if command is not None:
                return command
        if self._tight_law is not None and self._tight_ahead():
            return self._tight_law.compute(state, target, dt_s)
        return self.controller.compute(state, target, dt_s)

    def _steer_on_line(
        self, state: TrackingState, target: TrackingTarget, line_r: SeenLine
    ) -> ChassisCommand | None:
        """omega = v (0 - k_psi wrap(e_psi - theta_e)) on the image's line (path_preview.py
        with no curvature), where the path ahead is straight and agrees with the line
        (None elsewhere: a path that leaves the tape, a transfer, a guide, is the path's)."""
        chair = state.chair_pose
        if chair is None or target.count < 2 or not self._straight_ahead():
            return None
        e, e_psi = axle_errors(line_r, self._hitch)
        e_path, s_foot, s_mid, heading = path_frame(
            np.array([chair.x_m, chair.y_m]), target.waypoints_g
        )
        e_psi_path = wrap_angle(chair.yaw_rad - path_heading(s_foot, s_mid, heading))
        if abs(e - e_path) > LINE_AGREEMENT_M or abs(wrap_angle(e_psi - e_psi_path)) > (
            LINE_AGREEMENT_RAD
        ):
            return None
        s = self._s
        omega, error = preview_yaw_rate(
            e_psi,
            e,
            0.0,
            0.0,
            target.speed_mps,
            lateral_gain_per_m2=s.preview_lateral_gain_per_m2,
            heading_gain_per_m=s.preview_heading_gain_per_m,
        )
        return ChassisCommand(target.speed_mps, omega, 0.0, error, e)

    def _straight_ahead(self) -> bool:
        """The path from the reference point on, ``STRAIGHT_AHEAD_M`` of it (the chair's
        way to the view, beyond it predictions may bend), is one straight line within
        ``straight_path_tolerance_m``: not only the view."""
        key = (id(self._waypoints), self._progress)
        if self._straight is None or self._straight[0] != key:
            pts = self._waypoints[self._progress :]
            steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            pts = pts[: int(np.searchsorted(np.cumsum(steps), STRAIGHT_AHEAD_M)) + 1]
            self._straight = (key, _is_line(pts, self._s.straight_path_tolerance_m))
        return self._straight[1]

    def _tight_ahead(self) -> bool:
        """A tight arc (a corner's virtual arc) on the path near the reference point."""
        s = self._s
        i = min(self._progress, len(self._kappa))
        ahead = self._kappa[max(i - 2, 0) : i + TIGHT_WINDOW]
        return bool(len(ahead)) and float(np.max(np.abs(ahead))) >= s.tight_arc_curvature_per_m

    def _update_indices(self, state: TrackingState) -> bool:
        """Advance both indices; True when every waypoint has been used (lane lost)."""
        if len(self._waypoints) == 0:
            return True
        ref = state.reference_pose
        xy = np.array([ref.x_m, ref.y_m])
        self._progress = advance_index(
            xy, self._waypoints, self._yaws, self._progress, lookahead_m=0.0
        )
        last = len(self._waypoints) - 1
        stopped_on_last = (
            self._progress == last
            and self._planner.speed_mps == 0.0
            and waypoint_passed(
                xy, self._waypoints[last], float(self._yaws[last]), self._s.stop_tolerance_m
            )
        )
        if stopped_on_last:
            self._progress = last + 1  # halted on the last line: every waypoint is used
        self._target = max(
            self._target,
            lookahead_index(
                xy, self._waypoints, self._yaws, self._progress, lookahead_m=self._lookahead_m()
            ),
        )
        return self._progress >= len(self._waypoints)

    def _constraints(self, state: TrackingState) -> tuple[list[float], list[float]]:
        """Curvature limits at the waypoints ahead and a stop at the last one, as
        (distances, speeds) of ``SpeedConstraint`` s."""
        if not self.controller.uses_waypoints:
            return [], []
        ref = state.reference_pose
        i = self._progress
        if self._ahead is None or self._ahead[0] != i:
            self._ahead = (i, *self._waypoints_ahead(i))
        _, direction, along, limits_ahead, current = self._ahead
        rel = self._waypoints[i] - np.array([ref.x_m, ref.y_m])
        first = max(float(rel @ direction), 0.0)
        return waypoint_limits(first + along, limits_ahead, current_limit_mps=current)

    def _waypoints_ahead(self, i: int) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        """What ``_constraints`` needs from waypoint i on, fixed until i or the waypoints
        change: the lane direction at i, the arc length from i to each waypoint ahead,
        their speed limits and the limit of the waypoint just passed."""
        yaw = self._yaws[i]
        direction = np.array([math.cos(yaw), math.sin(yaw)])
        seg = np.linalg.norm(np.diff(self._waypoints[i:], axis=0), axis=1)
        along = np.concatenate([[0.0], np.cumsum(seg)])
        limits = self._limits
        current = float(limits[i - 1]) if i > 0 else math.inf
        return direction, along, limits[i:], current

    def _curvature_limits(self, kappa: FloatArray) -> FloatArray:
        s = self._s
        if not s.speed_profile:
            return np.full(len(kappa), self._cruise_speed())  # the paper's constant v_w
        limit = curvature_speed_limit(
            kappa,
            accel_lat_max_mps2=s.accel_lat_max_mps2 * s.lateral_plan_fraction,
            speed_max_mps=self._cruise_speed(),
        )
        if self.mode == "towing":
            d = self._drive
            wheel = towing_wheel_speed_limit(
                kappa,
                l_v_m=self._l_v,
                lever_m=d.half_wheelbase_m + d.half_track_m,
                wheel_radius_m=d.wheel_radius_m,
                wheel_max_radps=d.max_wheel_speed_radps * s.wheel_speed_margin,
            )
            limit = np.minimum(limit, wheel)
        return limit

    def _lookahead_m(self) -> float:
        s = self._s
        if self.mode == "towing":
            return s.towing_advance_lookahead_m
        return s.standalone_advance_lookahead_m

    def _cruise_speed(self) -> float:
        s = self._s
        return s.towing_speed_max_mps if self.mode == "towing" else s.standalone_speed_max_mps

    def _stop_reached(self, stop_distance_m: float | None) -> bool:
        return stop_distance_m is not None and stop_distance_m <= self._s.stop_tolerance_m

    def _status(self, lost: bool, plan: SpeedStep, stop_distance_m: float | None) -> TrackerStatus:
        if lost:
            return "lane_lost"
        if self._stop_reached(stop_distance_m) and self._planner.speed_mps == 0.0:
            return "stopped"
        braking = plan.braking_for
        if stop_distance_m is not None and braking is not None and braking.speed_mps == 0.0:
            return "stopping"
        return "tracking"

    def _drive_command(
        self,
        raw: ChassisCommand,
        accel_mps2: float,
        dt_s: float,
        status: TrackerStatus,
        yaw_rad: float,
    ) -> TrackerOutput:
        """Shared limits, allocation and wheel saturation (steps 4-5 of the module doc)."""
        towing = self.mode == "towing"
        omega, course = self._shape(raw, dt_s, yaw_rad)
        v = raw.speed_mps
        if towing:
            twist = hitched_towing_twist(v, omega, self._hitch)
        else:
            twist = np.array([v * math.cos(course), v * math.sin(course), omega])
        wheels = saturate_twist(twist, self._drive)
        if wheels.scale < 1.0:
            self._planner.cap(v * wheels.scale)
        self._omega = omega * wheels.scale
        v_out = v * wheels.scale
        command = ChassisCommand(
            v_out, self._omega, course, raw.heading_error_rad, raw.cross_track_m
        )
        return TrackerOutput(
            wheel_radps=wheels.wheel_radps,
            twist=wheels.twist,
            command=command,
            status=status,
            target_index=self._target,
            progress_index=self._progress,
            accel_mps2=accel_mps2,
            lateral_accel_mps2=(
                v_out * self._omega + self._seat_m * self._omega_rate if towing else 0.0
            ),
            saturation_scale=wheels.scale,
        )

    def _shape(self, raw: ChassisCommand, dt_s: float, yaw_rad: float) -> tuple[float, float]:
        """The yaw rate after the shared limits, and (standalone) the shaped course in R."""
        s = self._s
        towing = self.mode == "towing"
        omega, self._omega_rate = limit_yaw_rate(
            raw.yaw_rate_radps,
            raw.speed_mps,
            previous_radps=self._omega,
            previous_rate_radps2=self._omega_rate,
            dt_s=dt_s,
            yaw_rate_max_radps=s.yaw_rate_max_radps,
            yaw_accel_max_radps2=s.yaw_accel_max_radps2,
            yaw_jerk_max_radps3=s.yaw_jerk_max_radps3,
            accel_lat_max_mps2=s.accel_lat_max_mps2 * s.lateral_limit_margin
            if towing
            else math.inf,
            jerk_lat_max_mps3=s.jerk_max_mps3 if towing else math.inf,
            seat_offset_m=self._seat_m if towing else 0.0,
        )
        # A demand above the lateral limit slows the next steps (smoothly, by the planner).
        kappa_demand = abs(raw.yaw_rate_radps) / max(raw.speed_mps, 1e-3)
        self._demand_cap_mps = (
            math.sqrt(s.accel_lat_max_mps2 * s.lateral_plan_fraction / kappa_demand)
            if towing and kappa_demand > 0 and s.speed_profile
            else math.inf
        )
        if towing or raw.speed_mps == 0.0:
            self._course_g = None  # nothing to shape: the chair rolls forward, or at rest
            return omega, raw.course_rad
        target = yaw_rad + raw.course_rad
        previous = target if self._course_g is None else self._course_g
        self._course_g, self._course_rate = shape_course(
            target,
            previous,
            self._course_rate if self._course_g is not None else 0.0,
            dt_s,
            rate_max_radps=s.standalone_course_rate_max_radps,
            accel_max_radps2=s.standalone_course_accel_max_radps2,
        )
        return omega, wrap_angle(self._course_g - yaw_rad)


def _is_line(points: FloatArray, tolerance_m: float) -> bool:
    """At least three points, all within ``tolerance_m`` of their principal line."""
    if len(points) < 3:
        return False
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    normal = np.array([-vt[0, 1], vt[0, 0]])
    return float(np.max(np.abs(centred @ normal))) <= tolerance_m
