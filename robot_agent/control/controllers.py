"""The four lane-tracking laws behind one ``Controller`` interface, and their factory.

Each adapter only steers: the speed comes from the speed profile through
``TrackingTarget.speed_mps``, and the tracker applies the same yaw-rate, lateral
acceleration and wheel limits to all of them (tracker.py).
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import wrap_angle
from robot_agent.control.blended_stanley import desired_heading, heading_yaw_rate
from robot_agent.control.holonomic_follow import heading_rate, holonomic_course
from robot_agent.control.interface import (
    ChassisCommand,
    Controller,
    ControllerName,
    TrackingState,
    TrackingTarget,
)
from robot_agent.control.path_preview import (
    mean_curvature,
    path_frame,
    path_heading,
    preview_yaw_rate,
)
from robot_agent.control.pure_pursuit import lookahead_point, pursuit_curvature
from robot_agent.control.stanley import (
    nearest_path_point,
    stanley_steering_angle,
    towing_yaw_rate,
)
from robot_agent.control.visual_servo import visual_servo_yaw_rate
from robot_agent.settings import AgentSettings


class PaperController:
    """The paper's blended heading (Eq. 6): a unicycle on the chair axle when towing,
    a holonomic course with an independent heading standalone."""

    name: ControllerName = "paper"
    uses_waypoints = True

    def __init__(self, settings: AgentSettings) -> None:
        self._s = settings

    def compute(self, state: TrackingState, target: TrackingTarget, dt_s: float) -> ChassisCommand:
        s = self._s
        if state.chair_pose is None:
            robot = state.robot_pose
            course, d = holonomic_course(robot, target.point, target.yaw_rad, s.blend_distance_m)
            wz = heading_rate(
                robot.yaw_rad,
                target.yaw_rad,
                gain_per_s=s.standalone_heading_gain_per_s,
                heading_offset_rad=s.standalone_heading_offset_rad,
            )
            return ChassisCommand(target.speed_mps, wz, course, course, d)
        chair = state.chair_pose
        chair_xy = np.array([chair.x_m, chair.y_m])
        psi_des, d = desired_heading(chair_xy, target.point, target.yaw_rad, s.blend_distance_m)
        error = wrap_angle(psi_des - chair.yaw_rad)
        omega = heading_yaw_rate(error, target.speed_mps, s.heading_gain_per_m)
        return ChassisCommand(target.speed_mps, omega, 0.0, error, d)


class StanleyController:
    """Hoffmann et al.'s Stanley law; towing as a bicycle with wheelbase l_v."""

    name: ControllerName = "stanley"
    uses_waypoints = True

    def __init__(self, settings: AgentSettings) -> None:
        self._s = settings

    def compute(self, state: TrackingState, target: TrackingTarget, dt_s: float) -> ChassisCommand:
        s = self._s
        front = state.robot_pose  # the robot centre is the front axle in both modes
        e, path_yaw = nearest_path_point(
            np.array([front.x_m, front.y_m]), target.waypoints_g, target.lane_yaw_rad
        )
        heading = state.reference_pose.yaw_rad
        delta = stanley_steering_angle(
            wrap_angle(path_yaw - heading),
            e,
            target.speed_mps,
            gain_per_s=s.stanley_gain_per_s,
            softening_mps=s.stanley_softening_mps,
            max_steer_rad=s.stanley_max_steer_rad,
        )
        if state.chair_pose is None:
            wz = heading_rate(
                heading,
                path_yaw,
                gain_per_s=s.standalone_heading_gain_per_s,
                heading_offset_rad=s.standalone_heading_offset_rad,
            )
            return ChassisCommand(target.speed_mps, wz, delta, delta, e)
        omega = towing_yaw_rate(delta, target.speed_mps, state.l_v_m)
        return ChassisCommand(target.speed_mps, omega, 0.0, delta, e)


class PurePursuitController:
    """Pure pursuit from the reference point (the chair axle is the rear axle)."""

    name: ControllerName = "pure-pursuit"
    uses_waypoints = True

    def __init__(self, settings: AgentSettings) -> None:
        self._s = settings

    def compute(self, state: TrackingState, target: TrackingTarget, dt_s: float) -> ChassisCommand:
        ref = state.reference_pose
        ref_xy = np.array([ref.x_m, ref.y_m])
        nearest = int(np.argmin(np.linalg.norm(target.waypoints_g - ref_xy, axis=1)))
        goal = lookahead_point(
            ref_xy, target.waypoints_g, nearest + 1, self._s.pure_pursuit_lookahead_m
        )
        kappa = pursuit_curvature(ref, goal)
        alpha = wrap_angle(math.atan2(goal[1] - ref.y_m, goal[0] - ref.x_m) - ref.yaw_rad)
        return ChassisCommand(target.speed_mps, target.speed_mps * kappa, 0.0, alpha, 0.0)


class PreviewController:
    """Towing: the chair axle follows the path, its curvature fed forward ahead
    (path_preview.py). Standalone: the paper's holonomic law (the platform has no
    axle to keep on the path; its course is not shaped by a chair's heading lag)."""

    name: ControllerName = "preview"
    uses_waypoints = True

    def __init__(self, settings: AgentSettings) -> None:
        self._s = settings
        self._standalone = PaperController(settings)

    def compute(self, state: TrackingState, target: TrackingTarget, dt_s: float) -> ChassisCommand:
        chair = state.chair_pose
        if chair is None or target.count < 2:
            return self._standalone.compute(state, target, dt_s)
        s = self._s
        v = target.speed_mps
        e, s_foot, s_mid, heading = path_frame(np.array([chair.x_m, chair.y_m]), target.waypoints_g)
        ahead = s_foot + max(v, 0.0) * s.preview_time_s
        kappa = mean_curvature(ahead, s_mid, heading, window_m=s.preview_window_m)
        omega, error = preview_yaw_rate(
            chair.yaw_rad,
            e,
            path_heading(s_foot, s_mid, heading),
            kappa,
            v,
            lateral_gain_per_m2=s.preview_lateral_gain_per_m2,
            heading_gain_per_m=s.preview_heading_gain_per_m,
        )
        return ChassisCommand(v, omega, 0.0, error, e)


class VisualServoController:
    """Image-centre servoing on the camera-frame lane; ignores the waypoints."""

    name: ControllerName = "visual-servo"
    uses_waypoints = False

    def __init__(self, settings: AgentSettings) -> None:
        self._s = settings

    def compute(self, state: TrackingState, target: TrackingTarget, dt_s: float) -> ChassisCommand:
        lane = target.lane
        if lane is None:
            return ChassisCommand(target.speed_mps, 0.0)
        omega = visual_servo_yaw_rate(
            lane,
            target.speed_mps,
            offset_gain_per_m2=self._s.servo_offset_gain_per_m2,
            angle_gain_per_m=self._s.servo_angle_gain_per_m,
        )
        return ChassisCommand(target.speed_mps, omega, 0.0, lane.angle_rad, lane.offset_m)


_CONTROLLERS: dict[ControllerName, type[Controller]] = {
    "paper": PaperController,
    "stanley": StanleyController,
    "pure-pursuit": PurePursuitController,
    "visual-servo": VisualServoController,
    "preview": PreviewController,
}


def make_controller(name: ControllerName, settings: AgentSettings) -> Controller:
    """The named controller; a ValueError names the valid choices."""
    try:
        factory = _CONTROLLERS[name]
    except KeyError:
        choices = ", ".join(_CONTROLLERS)
        raise ValueError(f"unknown controller {name!r}; choose one of {choices}") from None
    return factory(settings)  # type: ignore[call-arg]
