"""The lane-following loop of paper Algorithm 1, against the ``Hardware`` protocol.

Call ``LaneFollower.tick()`` at the control rate (50 Hz by default) of the robot's
clock. Each tick:

1. reads the pose sensor (G_T_C2, paper Eq. 4) into a short history and derives
   the robot pose G_T_R and, towing, the chair pose G_T_W;
2. if a new camera frame is due (at most ``camera_rate_hz``), hands it to the
   vision pipeline on a worker thread (``perception.queue``); a frame's observation
   is applied ``perception_latency_s`` after its stamp: its waypoints go from C1
   to G with the pose AT THE FRAME'S STAMP (Eq. 2-3), the corner latch decides
   whether the frame may update the waypoints (frozen through a virtual arc), and
   they merge into the held path (control/waypoint_memory.py);
3. runs one ``LaneTracker`` step (controller, speed profile, limits, allocation,
   mecanum) and sends the wheel speeds.

With every waypoint used and no new lane in view the robot stops and the status
is ``lane_lost`` (Algorithm 1: v_w = 0); a new frame with the lane resumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray, Pose2D
from protocol.robot import RobotSpec, WheelchairModel
from robot_agent.control.allocation import chair_pose_from_robot
from robot_agent.control.controllers import make_controller
from robot_agent.control.hitch import HitchEstimator
from robot_agent.control.image_line import StraightTapeView
from robot_agent.control.interface import (
    ControllerName,
    DriveMode,
    LaneObservation,
    TrackingState,
)
from robot_agent.control.lane_prior import LanePrior, has_tight_arc
from robot_agent.control.mecanum import body_twist
from robot_agent.control.tracker import LaneTracker, TrackerOutput
from robot_agent.control.visual_servo import lane_observation_from_waypoints
from robot_agent.control.waypoint_memory import (
    extend_along_curvature,
    held_path_offset,
    lane_directions,
    median_spacing,
    merge_waypoints,
)
from robot_agent.hardware import CameraFrame, Hardware
from robot_agent.path_end import PathEnd, end_corner_waypoints, points_before_end
from robot_agent.perception import PerceivedFrame, Perception, PerceptionQueue
from robot_agent.pose_history import PoseHistory
from robot_agent.settings import AgentSettings
from robot_agent.stop_conditions import (
    StopAfterDistance,
    StopAtPoint,
    StopCondition,
    stop_distance_m,
)
from robot_agent.vision import frames
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.latch import CornerLatch, LatchEvent
from robot_agent.vision.pipeline import LaneObservation as VisionObservation
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.settings import VisionSettings

__all__ = [
    "FollowerStep",
    "LaneFollower",
    "PathEnd",
    "Perception",
    "PoseHistory",
    "StopAfterDistance",
    "StopAtPoint",
    "StopCondition",
]

FollowerStatus = Literal["searching", "tracking", "stopping", "stopped", "lane_lost"]
KEEP_BEHIND_M = 0.3  # [m] held waypoints this far behind the reference still serve Stanley
MEMORY_SPACING = 0.7  # held waypoints are thinned to this share of the frame's spacing
CORNER_MARGIN_M = 0.3  # [m] the corner law steers this far past a rounding's tangent points
MIN_FRESH_WAYPOINTS = 3  # a lane glimpsed at the edge of the view (2 points) is not taken
# [m] standalone, the camera 0.5 m ahead of the robot centre keeps arcs of 1.25 m in
# view; a lane with a tighter arc than this gets the map prior standalone too
STANDALONE_PRIOR_RADIUS_M = 1.0


@dataclass(frozen=True, slots=True)
class FollowerStep:
    """One control tick, for the caller's logs (trajectory CSV, plots)."""

    t_s: float
    status: FollowerStatus
    robot_pose: Pose2D  # estimated G_T_R
    chair_pose: Pose2D | None  # estimated G_T_W (towing)
    measured_twist: FloatArray  # (3,) from the wheel encoders, in R
    tracker: TrackerOutput
    frame_processed: bool
    latch_event: LatchEvent
    travelled_m: float


class LaneFollower:
    """Follows one coloured lane, towing a chair or standalone, until told to stop."""

    def __init__(
        self,
        hardware: Hardware,
        robot: RobotSpec,
        color: LaneColor,
        *,
        mode: DriveMode,
        controller: ControllerName | None = None,
        wheelchair: WheelchairModel | None = None,
        settings: AgentSettings | None = None,
        perception: Perception | None = None,
        stop: StopCondition | None = None,
        lane_prior_g: FloatArray | None = None,
        hitch: HitchEstimator | None = None,
        corner_radius_m: float | None = None,
    ) -> None:
        """``lane_prior_g``: the followed lane's centreline from the map (N x 2 in G,
        either direction), continued beyond the seen path
        (``AgentSettings.use_lane_prior``; control/lane_prior.py). ``hitch``: towing,
        the estimate of where the chair sits on the pads (control/hitch.py), fed with
        every pose reading and shared by the followers of one tow; None: a straight grip
        at l_v. ``controller``: the lane-tracking law alone (None: the settings' choice
        for the mode, ``towing_controller`` or ``standalone_controller``, towing with
        the image's law on straights and ``tight_arc_controller`` on tight arcs). ``corner_radius_m``: the virtual arc's radius
        (``VisionSettings.r_arc_m``, its default): with the prior registered, a sharp
        corner's arc is built on the map's vertex."""
        if (mode == "towing") != (wheelchair is not None):
            raise ValueError("towing needs the docked wheelchair model; standalone takes none")
        if hitch is not None and mode != "towing":
            raise ValueError("a hitch estimate is for towing; standalone takes none")
        self._hw = hardware
        self._robot = robot
        self._color = color
        self._s = settings or AgentSettings()
        self._l_v = wheelchair.l_v_m if wheelchair is not None else 0.0
        schedule = controller is None  # the settings' choice: with its schedule of laws
        if controller is None:
            towing = mode == "towing"
            controller = self._s.towing_controller if towing else self._s.standalone_controller
        self.tracker = LaneTracker(
            make_controller(controller, self._s),
            self._s,
            mode=mode,
            drive=robot.drive,
            l_v_m=self._l_v,
            seat_offset_m=(
                self._s.seat_position_fraction * wheelchair.caster_offset_m
                if wheelchair is not None
                else 0.0
            ),
            schedule=schedule,
        )
        self._frames = PerceptionQueue(
            perception or LanePerception(robot.camera),
            period_s=self._s.camera_period_s,
            latency_s=self._s.perception_latency_s,
        )
        self._latch = CornerLatch(paper_release=self._s.corner_release == "paper")
        self._c2_T_c1 = frames.c2_T_c1(robot)
        self._c2_T_r = robot.pose_sensor.robot_T_c2().inverse()
        # the image's line on straights (towing, the settings' law only): its odometry
        self._straight_tape = (
            StraightTapeView(robot.camera.robot_T_c1())
            if schedule and mode == "towing" and self._s.image_line_on_straights
            else None
        )
        self._poses = PoseHistory()
        self._stop = stop
        self._hitch = hitch
        self._path_end: PathEnd | None = None
        self.lane_prior = (
            LanePrior(
                lane_prior_g,
                fit_length_m=self._s.lane_prior_fit_length_m,
                max_residual_m=self._s.lane_prior_max_residual_m,
                max_offset_m=self._s.lane_prior_max_offset_m,
                extend_m=self._s.lane_prior_extend_m,
                corner_radius_m=corner_radius_m or VisionSettings().r_arc_m,
            )
            # towing, the camera looks past arcs of 1.25 m; on 0.4 m arcs (issue 13) the
            # tape leaves the 0.58 m wide view standalone as well
            if lane_prior_g is not None
            and self._s.use_lane_prior
            and (mode == "towing" or has_tight_arc(lane_prior_g, STANDALONE_PRIOR_RADIUS_M))
            else None
        )
        self._lane: LaneObservation | None = None
        self._last_t: float | None = None
        self._seen_lane = False
        self._travelled_m = 0.0
        self.lane_lost_events = 0
        self.frames_processed = 0
        self.last_observation: VisionObservation | None = None
        self._status: FollowerStatus = "searching"

    @property
    def settings(self) -> AgentSettings:
        return self._s

    @property
    def status(self) -> FollowerStatus:
        return self._status

    @property
    def virtual_arc_g(self) -> FloatArray | None:
        """The corner's virtual arc while the image is frozen through it, else None."""
        return self._latch.frozen_arc_g

    @property
    def lost_reason(self) -> str:
        """Why the lane is lost, in words (meaningful while the status is ``lane_lost``)."""
        obs = self.last_observation
        in_view = obs is not None and obs.lane_found
        if not self.tracker.controller.uses_waypoints or not in_view:
            return "no tape in view"  # the visual servo steers from the image alone
        if self._latch.frozen_arc_g is not None:
            return "the corner's waypoints are used up and the image is still frozen"
        return "every waypoint used, and the tape in view gave no new ones"

    @property
    def stop(self) -> StopCondition | None:
        """Where to stop; may be moved between ticks (e.g. by a localisation fix)."""
        return self._stop

    @stop.setter
    def stop(self, stop: StopCondition | None) -> None:
        self._stop = stop

    @property
    def color(self) -> LaneColor:
        """The lane colour followed."""
        return self._color

    @color.setter
    def color(self, color: LaneColor) -> None:
        """Follow another colour from the next frame on. The held waypoints stay (they
        lead onto the new tape); the corner latch starts afresh, so an arc frozen on
        the old tape is not held until the new one releases it."""
        if color != self._color:
            self._color = color
            self._latch.reset()
            if self._straight_tape is not None:
                self._straight_tape.clear()

    @property
    def path_end(self) -> PathEnd | None:
        """Where the followed path must end (None: wherever the tape leads); may be
        moved between ticks (a localisation fix). Applies to frames taken from then on."""
        return self._path_end

    @path_end.setter
    def path_end(self, end: PathEnd | None) -> None:
        self._path_end = end

    def halt(self) -> None:
        """The wheels were braked to rest from outside (a protective stop): the speed
        plan starts again from standstill."""
        self.tracker.halt()

    def guide(self, points_g: FloatArray) -> None:
        """Follow this path (the follower's frame, N x 2 in travel order) until the
        camera sees the lane again: a lost lane brought back into view from the map.
        Frames with the lane merge into it as usual."""
        pts = np.asarray(points_g, dtype=np.float64).reshape(-1, 2)
        if len(pts) >= 2:
            self._set_path(pts, lane_directions(pts))

    @property
    def hitch(self) -> HitchEstimator | None:
        """Towing: the chair's pose on the pads as estimated (None: straight at l_v)."""
        return self._hitch

    @property
    def done(self) -> bool:
        """Stopped at the stop condition, or halted with the lane lost."""
        return self._status == "stopped" or (
            self._status == "lane_lost" and self.tracker.speed_mps == 0.0
        )

    def tick(self) -> FollowerStep:
        """One control step at the hardware's current time."""
        now = self._hw.now_s()
        dt = self._s.control_dt_s if self._last_t is None else max(now - self._last_t, 1e-6)
        self._last_t = now
        reading = self._hw.read_pose()
        self._poses.add(reading.stamp_s, reading.g_T_c2)
        robot_pose = reading.g_T_c2.compose(self._c2_T_r)
        chair = self._chair_pose(reading.stamp_s, robot_pose)
        ref = robot_pose if chair is None else chair
        twist = body_twist(self._hw.read_wheel_speeds(), self._robot.drive)
        if self._straight_tape is not None:
            self._straight_tape.advance(now, twist, dt)
        processed, event = self._camera(now, np.array([ref.x_m, ref.y_m]))
        speed = float(twist[0]) if chair is not None else float(math.hypot(twist[0], twist[1]))
        self._travelled_m += abs(speed) * dt
        state = TrackingState(robot_pose, chair, speed)
        out = self.tracker.step(
            state,
            dt,
            lane=self._lane,
            stop_distance_m=self._stop_distance(ref),
            at_corner=self._at_corner(ref),
            seen_line=None if self._straight_tape is None else self._straight_tape.line_now(),
        )
        self._hw.set_wheel_speeds(out.wheel_radps)
        self._update_status(out)
        return FollowerStep(
            now, self._status, robot_pose, chair, twist, out, processed, event, self._travelled_m
        )

    def _at_corner(self, ref: Pose2D) -> bool:
        """On a sharp corner's virtual arc: frozen through the vision's, or within a
        rounding of the registered map lane (``CORNER_MARGIN_M`` beyond its tangent
        points, where the chair settles onto the exit)."""
        if self._latch.frozen_arc_g is not None:
            return True
        prior = self.lane_prior
        xy = np.array([ref.x_m, ref.y_m])
        return prior is not None and prior.near_corner(xy, margin_m=CORNER_MARGIN_M)

    def _chair_pose(self, stamp_s: float, robot_pose: Pose2D) -> Pose2D | None:
        """G_T_W towing (None standalone); a hitch estimate also steers the allocation."""
        if self._l_v <= 0.0:
            return None
        if self._hitch is None:
            return chair_pose_from_robot(robot_pose, self._l_v)
        r_t_w = self._hitch.update(stamp_s, robot_pose)
        self.tracker.set_hitch(r_t_w)
        return robot_pose.compose(r_t_w)

    def _camera(self, now_s: float, reference_xy: FloatArray) -> tuple[bool, LatchEvent]:
        """Hand a new frame to the vision worker if one is due, then apply the frames'
        observations due by now; returns (one applied, the last latch event)."""
        self._frames.offer(self._hw.read_camera(), self._color)
        applied = False
        event: LatchEvent = "none"
        for done in self._frames.due(now_s):
            # taken for the colour followed before a switch: the new tape's latch is fresh
            if done.color == self._color:
                applied = True
                event = self._apply(done, reference_xy) or event
        return applied, event

    def _apply(self, done: PerceivedFrame, reference_xy: FloatArray) -> LatchEvent | None:
        """Take one frame's observation; returns its latch event (None: no event)."""
        self.frames_processed += 1
        obs = self.last_observation = done.observation
        self._lane = lane_observation_from_waypoints(obs.waypoints_c1) if obs.lane_found else None
        # the seen path is kept for every controller: the visual servo steers from the
        # image alone, but where it must stop is measured along the path
        g_T_c1 = frames.g_T_c1(self._pose_at(done.frame), self._c2_T_c1)
        fresh = end_corner_waypoints(obs, g_T_c1, self._path_end)
        event: LatchEvent = "none"  # the latch never freezes on the end's corner
        from_map = False  # a corner's waypoints from the registered map lane
        if fresh is None:
            latch = self._latch.update(obs, g_T_c1)
            fresh, event = latch.waypoints_g, latch.event
            if event == "froze" and fresh is not None:
                mapped = self._corner_from_map(fresh)
                from_map, fresh = mapped is not fresh, mapped
        if fresh is not None:
            fresh = points_before_end(
                np.asarray(fresh, dtype=np.float64), self._path_end, frame_start=True
            )
        if fresh is not None and len(fresh) >= MIN_FRESH_WAYPOINTS:
            # a corner's waypoints hold the virtual arc, not the lane: not for the prior
            seen_lane = event != "froze"
            if self.lane_prior is not None and seen_lane:
                self.lane_prior.observe(fresh)
            # the vision's own virtual arc leaves the tape by design: no placement of it
            self._take_waypoints(
                fresh, reference_xy, use_prior=seen_lane, placed_tape=seen_lane or from_map
            )
        straight = self._lane is not None and obs.straight and self._latch.frozen_arc_g is None
        if straight and self._lane is not None:
            self._lane = replace(self._lane, straight=True)
        if self._straight_tape is not None:
            self._straight_tape.observe(done.frame.stamp_s, obs.centreline_c1 if straight else None)
        return None if event == "none" else event

    def _corner_from_map(self, corner_g: FloatArray) -> FloatArray:
        """A corner's waypoints: the vision's virtual arc, or with the prior registered
        the same arc on the map's vertex, from the same first waypoint on. The image
        shows the exit of a 120-135 degree corner as a stub at the edge of the view;
        the map knows its angle. Twice the prior's reach covers the arc (at most
        r_arc tan(75 deg) = 1.9 r_arc each side of a vertex the camera sees at most
        1.4 m ahead) and the exit beyond it."""
        prior = self.lane_prior
        if prior is None:
            return corner_g
        path = prior.through_corner(
            corner_g[0],
            spacing_m=max(median_spacing(corner_g), 0.02),
            length_m=2.0 * self._s.lane_prior_extend_m,
        )
        if path is None or len(path[0]) < MIN_FRESH_WAYPOINTS:
            return corner_g
        # no freeze: the map's arc is the same from every frame that shows the corner,
        # and the image's exit (which would release the freeze) may be tens of degrees off
        self._latch.reset()
        return path[0]

    def _pose_at(self, frame: CameraFrame) -> Pose2D:
        try:
            return self._poses.at(frame.stamp_s)
        except LookupError:
            return self._hw.read_pose().g_T_c2

    def _take_waypoints(
        self,
        fresh_g: FloatArray,
        reference_xy: FloatArray,
        *,
        use_prior: bool,
        placed_tape: bool,
    ) -> None:
        spacing = median_spacing(fresh_g)
        merged, yaws = self._merged(fresh_g, reference_xy, spacing, placed_tape=placed_tape)
        spacing = max(spacing, 0.02)
        extended = (
            self.lane_prior.extend(merged, yaws, spacing_m=spacing)
            if self.lane_prior is not None and use_prior
            else None
        )
        if extended is not None:
            self._set_path(*extended)
            return
        self._set_path(*self._predicted(merged, yaws, spacing))

    def _merged(
        self, fresh_g: FloatArray, reference_xy: FloatArray, spacing_m: float, *, placed_tape: bool
    ) -> tuple[FloatArray, FloatArray]:
        """The held path with the frame's waypoints merged in (waypoint memory), or the
        frame's waypoints alone (Algorithm 1: a new image replaces the list). A frame
        that places the tape (the seen lane, or a corner's arc from the registered map
        lane; not the vision's own virtual arc) first moves the held path, towing,
        ``drift_compensation_gain`` of the way onto its own placement of the tape
        (``held_path_offset``). The held points in view were placed by the frame before,
        so the offset is one frame's drift increment, and applying it whole each frame
        keeps every held point where the newest pose puts the tape: the chair follows
        the tape, not where the pose of a metre ago saw it."""
        if not self._s.waypoint_memory:
            return fresh_g, lane_directions(fresh_g)
        held = self.tracker.waypoints_g
        gain = self._s.drift_compensation_gain
        # towing only: standalone the view starts 0.5 m ahead of the reference, not
        # 1.15 m, and shifting the held path lost the lane after left-135's corner
        towing = self.tracker.mode == "towing"
        shift = held_path_offset(held, fresh_g) if gain > 0.0 and placed_tape and towing else None
        if shift is not None:
            held = held + gain * shift  # the memory follows the newest frame's placement
        return merge_waypoints(
            held,
            self.tracker.lane_yaw_rad,
            fresh_g,
            lane_directions(fresh_g),
            reference_xy,
            keep_behind_m=KEEP_BEHIND_M,
            min_spacing_m=MEMORY_SPACING * spacing_m,
        )

    def _predicted(
        self, points_g: FloatArray, yaws: FloatArray, spacing_m: float
    ) -> tuple[FloatArray, FloatArray]:
        """The path continued along its end curvature (curve prediction, towing only)."""
        s = self._s
        return extend_along_curvature(
            points_g,
            yaws,
            fit_length_m=s.curve_fit_length_m,
            # only a towed chair's camera loses tight arcs; standalone it sees them
            extend_m=s.curve_prediction_m if self.tracker.mode == "towing" else 0.0,
            spacing_m=spacing_m,
            min_curvature_per_m=s.curve_prediction_min_curvature_per_m,
        )

    def _set_path(self, points_g: FloatArray, yaws: FloatArray) -> None:
        """Hand the path to the tracker, cut at the path end (predictions may pass it)."""
        kept = points_before_end(points_g, self._path_end)
        n = len(points_g) if kept is None else len(kept)
        self.tracker.set_waypoints(points_g[:n], yaws[:n])
        self._seen_lane = True

    def _stop_distance(self, ref: Pose2D) -> float | None:
        if self._stop is None:
            return None
        return stop_distance_m(
            self._stop,
            travelled_m=self._travelled_m,
            path_g=self.tracker.waypoints_g,
            reference_xy=np.array([ref.x_m, ref.y_m]),
        )

    def _update_status(self, out: TrackerOutput) -> None:
        if out.status == "lane_lost" and not self._seen_lane:
            self._status = "searching"
            return
        if out.status == "lane_lost" and self._status != "lane_lost":
            self.lane_lost_events += 1
        self._status = out.status
