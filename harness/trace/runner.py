"""One lane-tracing run: the agent's own stack on one lane, judged by ground truth.

Towing runs start with a real docking: the chair waits behind the start station
and the agent's ``DockingSequence`` reverses onto it, so the coupling (and any
skew it leaves) is the one a ride would have. Then ``LaneFollower`` follows the
lane at the agent's control rate while the world steps at its own fixed dt, and
stops at the end station. The agent sees only ``SimHardware``; every figure here
comes from ``world.truth``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from harness.errors import HarnessError
from harness.trace.course import CourseSpec
from harness.trace.metrics import TraceMetrics, corner_zones, max_abs, rms, split_by_zones
from protocol.geometry import Pose2D, project_onto_polyline
from protocol.robot import DEFAULT_WHEELCHAIR, WHEELCHAIR_CATALOG, RobotSpec, WheelchairModel
from robot_agent.control.interface import ControllerName, DriveMode
from robot_agent.lane_follower import FollowerStep, LaneFollower, StopAtPoint
from robot_agent.mission.context import motion_context
from robot_agent.mission.docking import DockingSequence
from robot_agent.mission.settings import MissionSettings
from robot_agent.settings import AgentSettings
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.map_colors import map_lane_color
from robot_agent.vision.settings import VisionSettings
from sim.hardware import SimHardware
from sim.lighting import LightingPreset
from sim.towing import CouplingFault
from sim.world import World

ROBOT_ID = "tracer"
PRE_DOCK_GAP_M = 0.35  # [m] the robot starts this far ahead of its docked pose
DOCK_TIME_LIMIT_S = 90.0  # [s] of simulated time for the docking before the trace
COMPLETE_TOLERANCE_M = 0.25  # [m] stopped this close to the end station counts as arrived
Progress = Callable[[float], None]  # fraction of the course done


@dataclass(frozen=True, slots=True)
class TraceOptions:
    mode: DriveMode = "towing"
    controller: ControllerName | None = None  # None: the agent settings' choice for the mode
    wheelchair: str = DEFAULT_WHEELCHAIR
    lighting: LightingPreset = "nominal"
    seed: int = 0
    camera_hz: float = 30.0
    time_limit_s: float = 240.0
    record: bool = False  # keep every control step (for --trajectory and --plot)
    lane_prior: bool = True  # give the agent the map's lane centreline (False: vision only)


@dataclass(frozen=True, slots=True)
class StepRow:
    """One control step; the columns of ``--trajectory`` (docs/trace.md)."""

    t_s: float
    mode: str
    status: str
    true_robot: Pose2D
    true_chair: Pose2D | None
    est_robot: Pose2D
    cmd_twist: tuple[float, float, float]
    actual_twist: tuple[float, float, float]
    target_xy: tuple[float, float] | None
    cross_track_m: float
    lane_s_m: float
    lateral_accel_mps2: float
    jerk_mps3: float
    slip_mps: float


@dataclass
class TraceResult:
    course: CourseSpec
    options: TraceOptions
    metrics: TraceMetrics
    rows: list[StepRow] = field(default_factory=list)
    waypoints_g: list[tuple[float, float]] = field(default_factory=list)
    zones: list[tuple[float, float]] = field(default_factory=list)


class TraceError(HarnessError, RuntimeError):
    """The run could not start (e.g. the docking before a towing run failed)."""


def run_trace(
    course: CourseSpec,
    options: TraceOptions,
    *,
    spec: RobotSpec | None = None,
    settings: AgentSettings | None = None,
    progress: Progress | None = None,
) -> TraceResult:
    spec = spec or RobotSpec()
    settings = settings or AgentSettings()
    law = options.controller  # None: the settings' choice and schedule (LaneFollower)
    if options.controller is None:
        towing = options.mode == "towing"
        chosen = settings.towing_controller if towing else settings.standalone_controller
        options = replace(options, controller=chosen)
    options = replace(options, lane_prior=options.lane_prior and settings.use_lane_prior)
    model = _model(options)
    hospital_world = World(
        course.hospital,
        spec=spec,
        seed=options.seed,
        lighting=options.lighting,
        camera_hz=options.camera_hz,
    )
    wall0 = time.perf_counter()
    start = course.start_pose()
    hw = _place(hospital_world, start, model, spec, settings)
    t0 = hospital_world.t_s
    follower = LaneFollower(
        hw,
        spec,
        _color(course, VisionSettings()),
        mode=options.mode,
        controller=law,
        wheelchair=model,
        settings=settings,
        stop=_stop_point(course, model),
        lane_prior_g=course_lane_prior(course) if options.lane_prior else None,
    )
    run = _Run(hospital_world, course, follower, options, settings)
    run.loop(progress)
    return run.result(start, time.perf_counter() - wall0, t0)


def _model(options: TraceOptions) -> WheelchairModel | None:
    if options.mode == "standalone":
        return None
    try:
        return WHEELCHAIR_CATALOG[options.wheelchair]
    except KeyError:
        known = ", ".join(WHEELCHAIR_CATALOG)
        raise TraceError(
            f"--wheelchair: unknown model {options.wheelchair!r} (known: {known})"
        ) from None


def _color(course: CourseSpec, vision: VisionSettings) -> LaneColor:
    """The course lane's colour, kept apart from every other tape of the map."""
    return map_lane_color(course.hospital, course.lane, vision)


def course_lane_prior(course: CourseSpec) -> np.ndarray:
    """The course lane's centreline from the map, in the direction of travel."""
    pts = course.lane.centreline
    return pts if course.direction > 0 else pts[::-1].copy()


def _stop_point(course: CourseSpec, model: WheelchairModel | None) -> StopAtPoint:
    """Where the reference point stops: the end station, or l_v short of it towing
    (the station pose is the ROBOT's docked pose; the chair axle trails by l_v)."""
    end = course.end.pose
    if model is None:
        return StopAtPoint(end.x, end.y)
    s = course.end_s_m - course.direction * model.l_v_m
    pts = course.lane.centreline
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    x = float(np.interp(s, cum, pts[:, 0]))
    y = float(np.interp(s, cum, pts[:, 1]))
    return StopAtPoint(x, y)


def _place(
    world: World,
    start: Pose2D,
    model: WheelchairModel | None,
    spec: RobotSpec,
    settings: AgentSettings,
) -> SimHardware:
    """Put the robot at the start; towing, dock onto a chair waiting behind it first."""
    if model is None:
        world.add_robot(ROBOT_ID, start)
        return SimHardware(world, ROBOT_ID)
    world.add_robot(ROBOT_ID, start.compose(Pose2D(PRE_DOCK_GAP_M, 0.0, 0.0)))
    world.place_wheelchair(model.name, start.compose(Pose2D(-model.l_v_m, 0.0, 0.0)))
    hw = SimHardware(world, ROBOT_ID)
    # the chair waits exactly at the docking pose: measuring it first would only add the
    # pose sensor's drift over two half turns to the trace's start
    blind = MissionSettings(dock_measure_chair=False)
    context = motion_context(hw, spec, agent=settings, settings=blind)
    docking = DockingSequence(context, start, wheelchair_model=model.name)
    c2_T_r = spec.pose_sensor.robot_T_c2().inverse()
    ticks = max(1, round(settings.control_dt_s / world.dt_s))
    while not docking.done and world.t_s < DOCK_TIME_LIMIT_S:
        pose = hw.read_pose().g_T_c2.compose(c2_T_r)
        docking.step(pose, settings.control_dt_s)
        for _ in range(ticks):
            world.step()
    result = docking.result
    if result is None or not result.success:
        reason = result.reason if result else "docking did not finish in time"
        raise TraceError(f"docking before the trace failed: {reason}")
    world.drain_events()
    return hw


class _Run:
    """The control loop and the ground-truth bookkeeping of one trace."""

    def __init__(
        self,
        world: World,
        course: CourseSpec,
        follower: LaneFollower,
        options: TraceOptions,
        settings: AgentSettings,
    ) -> None:
        self.world = world
        self.course = course
        self.follower = follower
        self.options = options
        self.ticks = max(1, round(settings.control_dt_s / world.dt_s))
        self.samples: list[tuple[float, float]] = []  # (lane s, cross-track)
        self.rows: list[StepRow] = []
        self.waypoints: dict[tuple[int, int], tuple[float, float]] = {}
        self.lane_losses = 0
        self.coupling_faults = 0
        self.max_lat = self.max_long = self.max_jerk = self.max_slip = 0.0
        self.distance_m = 0.0
        self._last_status = ""
        self._lost: tuple[float, str] | None = None  # (along the course, why) at the last loss
        self._last_xy: tuple[float, float] | None = None
        self._done = 0.0

    def loop(self, progress: Progress | None) -> None:
        length = abs(self.course.end_s_m - self.course.start_s_m)
        t_end = self.world.t_s + self.options.time_limit_s
        while self.world.t_s < t_end:
            step = self.follower.tick()
            for _ in range(self.ticks):
                self.world.step()
            self._observe(step)
            if self.follower.done or self.coupling_faults:
                break
            if progress is not None and self.samples:
                done = (self.samples[-1][0] - self.course.start_s_m) * self.course.direction
                self._done = max(self._done, min(1.0, done / max(length, 1e-6)))
                progress(self._done)

    def _observe(self, step: FollowerStep) -> None:
        truth = self.world.truth
        for event in self.world.drain_events():
            if isinstance(event, CouplingFault):
                self.coupling_faults += 1
        x, y = truth.point_xy(ROBOT_ID, "reference")
        e, s, _ = project_onto_polyline(self.course.lane.centreline, np.array([x, y]))
        if step.status == "lane_lost" and self._last_status != "lane_lost":
            self.lane_losses += 1
            self._lost = (self._along(s), self.follower.lost_reason)
        self._last_status = step.status
        self.samples.append((s, e))
        if self._last_xy is not None:
            self.distance_m += math.hypot(x - self._last_xy[0], y - self._last_xy[1])
        self._last_xy = (x, y)
        motion = truth.motion(ROBOT_ID)
        self.max_lat = max(self.max_lat, abs(motion.lateral_accel_mps2))
        self.max_long = max(self.max_long, abs(motion.longitudinal_accel_mps2))
        self.max_jerk = max(self.max_jerk, motion.jerk_mps3)
        self.max_slip = max(self.max_slip, abs(motion.chair_slip_mps))
        for wp in self.follower.tracker.waypoints_g:
            key = (round(float(wp[0]) * 50), round(float(wp[1]) * 50))
            self.waypoints.setdefault(key, (float(wp[0]), float(wp[1])))
        if self.options.record:
            self.rows.append(self._row(step, e, s, motion.lateral_accel_mps2, motion.jerk_mps3))

    def _along(self, s_m: float) -> float:
        """Distance along the course from its start to the lane position ``s_m``."""
        return (s_m - self.course.start_s_m) * self.course.direction

    def _failure(self, outcome: str, stop_error_m: float) -> tuple[float | None, str | None]:
        """(where along the course, why) a run that did not complete failed."""
        if outcome == "completed":
            return None, None
        at = self._along(self.samples[-1][0]) if self.samples else 0.0
        if outcome == "lane_lost" and self._lost is not None:
            return round(self._lost[0], 3), f"lane lost: {self._lost[1]}"
        reasons = {
            "coupling_fault": "the chair's coupling faulted",
            "missed_stop": f"stopped {stop_error_m:.2f} m from the end station",
            "timeout": f"not at the end within {self.options.time_limit_s:.0f} s",
        }
        return round(at, 3), reasons.get(outcome, outcome)

    def _row(self, step: FollowerStep, e: float, s: float, lat: float, jerk: float) -> StepRow:
        truth = self.world.truth
        chair_id = truth.towed_chair(ROBOT_ID)
        cmd = step.tracker.twist
        body = self.world.robot(ROBOT_ID).body.twist
        wps = self.follower.tracker.waypoints_g
        idx = step.tracker.target_index
        target = (float(wps[idx][0]), float(wps[idx][1])) if 0 <= idx < len(wps) else None
        return StepRow(
            t_s=step.t_s,
            mode=self.options.mode,
            status=step.status,
            true_robot=truth.robot_pose(ROBOT_ID),
            true_chair=truth.chair_pose(chair_id) if chair_id else None,
            est_robot=step.robot_pose,
            cmd_twist=(float(cmd[0]), float(cmd[1]), float(cmd[2])),
            actual_twist=(float(body[0]), float(body[1]), float(body[2])),
            target_xy=target,
            cross_track_m=e,
            lane_s_m=s,
            lateral_accel_mps2=lat,
            jerk_mps3=jerk,
            slip_mps=truth.motion(ROBOT_ID).chair_slip_mps,
        )

    def result(self, start: Pose2D, wall_s: float, t0: float) -> TraceResult:
        r_arc = VisionSettings().r_arc_m
        zones = corner_zones(self.course.lane, r_arc)
        arr = np.array(self.samples) if self.samples else np.zeros((0, 2))
        outside, inside = split_by_zones(arr[:, 0], arr[:, 1], zones)
        robot = self.world.truth.robot_pose(ROBOT_ID)
        end = self.course.end.pose
        stop_error = math.hypot(robot.x_m - end.x, robot.y_m - end.y)
        stopped = self.follower.status == "stopped"
        completed = stopped and stop_error <= COMPLETE_TOLERANCE_M and not self.coupling_faults
        outcome = (
            "completed"
            if completed
            else "coupling_fault"
            if self.coupling_faults
            else "lane_lost"
            if self.follower.status == "lane_lost"
            else "missed_stop"
            if stopped
            else "timeout"
        )
        failed_at, why = self._failure(outcome, stop_error)
        metrics = TraceMetrics(
            completed=completed,
            cross_track_rms_m=rms(outside),
            cross_track_max_m=max_abs(outside),
            corner_max_offset_m=max_abs(inside),
            lane_losses=self.lane_losses,
            coupling_faults=self.coupling_faults,
            max_lateral_accel_mps2=self.max_lat,
            max_longitudinal_accel_mps2=self.max_long,
            max_jerk_mps3=self.max_jerk,
            max_slip_mps=self.max_slip,
            stop_error_m=stop_error,
            distance_m=self.distance_m,
            sim_time_s=self.world.t_s - t0,
            wall_time_s=wall_s,
            frames_processed=self.follower.frames_processed,
            outcome=outcome,
            failed_at_m=failed_at,
            failure_reason=why,
        )
        del start
        return TraceResult(
            self.course, self.options, metrics, self.rows, list(self.waypoints.values()), zones
        )
