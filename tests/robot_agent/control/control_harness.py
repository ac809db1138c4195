"""A kinematic stand-in for the robot, used only by the control tests (never ``sim``).

The robot pose is integrated exactly on SE(2) from the body twist the commanded
wheel speeds produce (forward kinematics M+), so the mecanum signs are part of
the loop; a docked chair's pose follows from the robot's (allocation.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from protocol.geometry import FloatArray, Pose2D, project_onto_polyline, wrap_angle
from protocol.robot import MecanumSpec
from robot_agent.control.allocation import chair_pose_from_robot, robot_pose_from_chair
from robot_agent.control.controllers import make_controller
from robot_agent.control.interface import ControllerName, DriveMode, TrackingState
from robot_agent.control.mecanum import body_twist
from robot_agent.control.tracker import LaneTracker, TrackerOutput
from robot_agent.control.visual_servo import lane_observation_from_waypoints
from robot_agent.settings import AgentSettings

L_V_M = 0.64  # [m] standard-18 wheelchair
DRIVE = MecanumSpec()


def straight_lane(length_m: float = 8.0, step_m: float = 0.02) -> tuple[FloatArray, FloatArray]:
    """A lane along +x from the origin: dense points and their directions."""
    x = np.arange(0.0, length_m + step_m, step_m)
    return np.column_stack([x, np.zeros_like(x)]), np.zeros_like(x)


def arc_lane(
    radius_m: float, lead_in_m: float = 1.0, arc_length_m: float = 8.0, step_m: float = 0.01
) -> tuple[FloatArray, FloatArray]:
    """A straight lead-in along +x, then a left arc of ``radius_m``."""
    lead = np.arange(0.0, lead_in_m, step_m)
    theta = np.arange(0.0, arc_length_m / radius_m, step_m / radius_m)
    arc = np.column_stack([lead_in_m + radius_m * np.sin(theta), radius_m * (1.0 - np.cos(theta))])
    pts = np.vstack([np.column_stack([lead, np.zeros_like(lead)]), arc])
    return pts, np.concatenate([np.zeros_like(lead), theta])


def sample_waypoints(
    lane: FloatArray, yaws: FloatArray, spacing_m: float
) -> tuple[FloatArray, FloatArray]:
    """Waypoints every ``spacing_m`` along a dense lane, with the lane direction at each."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(lane, axis=0), axis=1))])
    idx = np.searchsorted(s, np.arange(0.0, s[-1], spacing_m))
    return lane[idx], yaws[idx]


@dataclass
class KinematicRobot:
    """Exact SE(2) integration of the twist realised by the wheel speeds."""

    pose: Pose2D
    l_v_m: float | None = None
    speed_mps: float = 0.0

    @property
    def chair_pose(self) -> Pose2D | None:
        return None if self.l_v_m is None else chair_pose_from_robot(self.pose, self.l_v_m)

    def drive(self, wheel_radps: FloatArray, dt_s: float) -> FloatArray:
        twist = body_twist(wheel_radps, DRIVE)
        vx, vy, wz = twist
        th = wz * dt_s
        if abs(th) < 1e-9:
            dx, dy = vx * dt_s, vy * dt_s
        else:
            sin_c, cos_c = math.sin(th) / wz, (1.0 - math.cos(th)) / wz
            dx, dy = sin_c * vx - cos_c * vy, cos_c * vx + sin_c * vy
        self.pose = self.pose.compose(Pose2D(float(dx), float(dy), float(th)))
        self.speed_mps = float(vx) if self.l_v_m is not None else float(math.hypot(vx, vy))
        return twist

    def state(self) -> TrackingState:
        return TrackingState(self.pose, self.chair_pose, self.speed_mps)


@dataclass
class Trace:
    """Per-step record of a run: distance travelled, true cross-track, commands."""

    s_m: list[float] = field(default_factory=list)
    cross_track_m: list[float] = field(default_factory=list)
    heading_error_rad: list[float] = field(default_factory=list)
    outputs: list[TrackerOutput] = field(default_factory=list)
    twists: list[FloatArray] = field(default_factory=list)

    def array(self, name: str) -> FloatArray:
        return np.asarray(getattr(self, name), dtype=np.float64)


def start_pose(
    lane: FloatArray, yaws: FloatArray, *, lateral_m: float, yaw_offset_rad: float, along_m: float
) -> Pose2D:
    """A reference pose ``lateral_m`` left of the lane point at ``along_m``, yawed off it."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(lane, axis=0), axis=1))])
    i = int(np.searchsorted(s, along_m))
    yaw = float(yaws[i])
    x = lane[i, 0] - math.sin(yaw) * lateral_m
    y = lane[i, 1] + math.cos(yaw) * lateral_m
    return Pose2D(float(x), float(y), wrap_angle(yaw + yaw_offset_rad))


def run_lane(
    controller: ControllerName,
    mode: DriveMode,
    lane: tuple[FloatArray, FloatArray],
    *,
    lateral_m: float = 0.0,
    yaw_offset_rad: float = 0.0,
    distance_m: float = 3.0,
    spacing_m: float = 0.15,
    settings: AgentSettings | None = None,
    stop_at_m: float | None = None,
    max_time_s: float = 60.0,
) -> Trace:
    """Drive a lane from an offset start until ``distance_m`` travelled (or stopped).

    The offset applies to the reference point (the chair axle when towing). The
    visual servo gets the lane as the camera would see it: the first two waypoints
    ahead of the camera's footprint, in C1.
    """
    cfg = settings or AgentSettings()
    pts, yaws = lane
    ref = start_pose(pts, yaws, lateral_m=lateral_m, yaw_offset_rad=yaw_offset_rad, along_m=0.5)
    towing = mode == "towing"
    robot = KinematicRobot(
        robot_pose_from_chair(ref, L_V_M) if towing else ref, L_V_M if towing else None
    )
    tracker = LaneTracker(
        make_controller(controller, cfg),
        cfg,
        mode=mode,
        drive=DRIVE,
        l_v_m=L_V_M if towing else 0.0,
    )
    wps, wyaws = sample_waypoints(pts, yaws, spacing_m)
    tracker.set_waypoints(wps, wyaws)
    trace, travelled, dt = Trace(), 0.0, cfg.control_dt_s
    for _ in range(int(max_time_s / dt)):
        state = robot.state()
        ref_pose = state.reference_pose
        stop = None if stop_at_m is None else stop_at_m - travelled
        lane_obs = _camera_lane(robot.pose, wps) if controller == "visual-servo" else None
        out = tracker.step(state, dt, lane=lane_obs, stop_distance_m=stop)
        twist = robot.drive(out.wheel_radps, dt)
        travelled += robot.speed_mps * dt
        dist, _, lane_yaw = project_onto_polyline(pts, np.array([ref_pose.x_m, ref_pose.y_m]))
        trace.s_m.append(travelled)
        trace.cross_track_m.append(dist)
        trace.heading_error_rad.append(wrap_angle(ref_pose.yaw_rad - lane_yaw))
        trace.outputs.append(out)
        trace.twists.append(twist)
        halted = out.status in ("stopped", "lane_lost") and out.command.speed_mps == 0.0
        if travelled >= distance_m or halted:
            break
    return trace


def _camera_lane(robot_pose: Pose2D, waypoints_g: FloatArray):  # type: ignore[no-untyped-def]
    """The lane in C1 near the bottom of the view: waypoints in the camera's floor footprint."""
    c1 = robot_pose.compose(Pose2D(0.26, 0.0, 0.0))
    local = c1.inverse().apply(waypoints_g)
    inside = (local[:, 0] > 0.2) & (local[:, 0] < 1.0) & (np.abs(local[:, 1]) < 0.6)
    visible = local[inside]
    if len(visible) < 2:
        return None
    return lane_observation_from_waypoints(visible)
