"""Re-anchoring the drifting T265 pose on the floor's ArUco fiducials.

Two frames, as in ROS's map/odom split: the lane follower steers in the pose
sensor's own drifting frame O (smooth, locally exact), the mission works in G.
The agent keeps the correction G_T_O on top of the reading:

    G_T_R = G_T_O * O_T_C2 * C2_T_R                                           (1)

A tag seen by the camera C1 gives C1_T_tag from its four corners (each pixel
through the ground homography, a rigid fit to the tag's square); with the tag's
known G_T_tag from the map, and the raw pose at the frame's stamp,

    G_T_R,meas = G_T_tag * (C1_T_tag)^-1 * (R_T_C1)^-1                        (2)

The correction is filtered: a diagonal Kalman step on (x, y, yaw) of G_T_R whose
variance grows with the distance driven (the T265's random walk, PoseSensorSpec)
and whose fix noise grows with the tag's distance from the camera. A fix farther
from the estimate than ``tag_gate_sigmas`` standard deviations (a tag moved or
misread) is rejected, never applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from protocol.hospital_map import Fiducial, HospitalMap
from protocol.robot import RobotSpec
from robot_agent.hardware import CameraFrame, PoseReading
from robot_agent.mission.fiducials import FiducialDetector, TagSighting
from robot_agent.mission.settings import MissionSettings
from robot_agent.pose_history import PoseHistory


def _same_place(a: Pose2D, b: Pose2D) -> bool:
    return a.distance_to(b) < 0.01 and abs(wrap_angle(a.yaw_rad - b.yaw_rad)) < 0.005


LOST_SIGMA_M = 0.10  # [m] above this, frames with no tag expected are searched whole
LOST_SEARCH_EVERY = 5  # ... every fifth one (a full-frame search costs a few ms)
MISSING_SIGMA_M = 0.15  # [m] above this the estimate may just be looking in the wrong place


@dataclass(frozen=True, slots=True)
class TagFix:
    """One sighting judged by the filter."""

    tag_id: int
    stamp_s: float
    accepted: bool
    innovation_m: float  # measured minus estimated robot position, metres
    innovation_yaw_rad: float
    measured: Pose2D  # G_T_R from the tag, Eq. (2)


def rigid_offset(target: Pose2D, raw_robot: Pose2D) -> Pose2D:
    """G_T_O that maps the raw robot pose onto ``target``: target * raw^-1 (Eq. 1)."""
    return target.compose(raw_robot.inverse())


class Localization:
    """The agent's own pose in G: the T265 reading, corrected by floor fiducials."""

    def __init__(
        self, hospital: HospitalMap, robot: RobotSpec, settings: MissionSettings | None = None
    ) -> None:
        self._s = settings or MissionSettings()
        self._robot = robot
        self._c2_T_r = robot.pose_sensor.robot_T_c2().inverse()
        self._r_T_c1 = robot.camera.robot_T_c1()
        self._tags = {f.id: f for f in hospital.fiducials}
        self.detector = FiducialDetector(hospital, robot.camera, self._s)
        self._raw_history = PoseHistory(span_s=2.0)
        self.g_T_o = Pose2D()
        self._var = np.array(
            [
                self._s.initial_sigma_m**2,
                self._s.initial_sigma_m**2,
                self._s.initial_yaw_sigma_rad**2,
            ]
        )
        self._cov_p_yaw = 0.0  # position-yaw covariance (isotropic model), m rad
        self._expected_cache: tuple[Pose2D, list[Fiducial]] | None = None
        self._frames = 0
        self._raw_robot: Pose2D | None = None
        self.fixes: list[TagFix] = []
        self.seen: dict[int, float] = {}  # tag id -> last time it gave an accepted fix
        self.expected_frames: dict[int, int] = {}  # tag id -> frames it should have been seen
        self.missing: set[int] = set()

    # --- the pose ---------------------------------------------------------------------

    @property
    def raw_robot_pose(self) -> Pose2D:
        """O_T_R: the robot in the pose sensor's own (drifting) frame."""
        if self._raw_robot is None:
            raise LookupError("no pose reading yet")
        return self._raw_robot

    @property
    def robot_pose(self) -> Pose2D:
        """G_T_R, Eq. (1)."""
        return self.g_T_o.compose(self.raw_robot_pose)

    @property
    def sigma_m(self) -> float:
        """One standard deviation of the position estimate (larger axis)."""
        return math.sqrt(float(max(self._var[0], self._var[1])))

    def reset(self, robot_pose: Pose2D) -> None:
        """The robot is known to be at ``robot_pose`` (placed on the floor by staff)."""
        self.g_T_o = rigid_offset(robot_pose, self.raw_robot_pose)

    def update_pose(self, reading: PoseReading) -> None:
        """Every tick: the newest T265 reading; the variance grows with the path driven."""
        raw = reading.g_T_c2.compose(self._c2_T_r)
        if self._raw_robot is not None:
            spec = self._robot.pose_sensor
            turned = abs(wrap_angle(raw.yaw_rad - self._raw_robot.yaw_rad))
            ds = raw.distance_to(self._raw_robot) + turned * spec.mount_x_m  # C2's path
            # var_p' = q_p + 2 c, c' = var_psi, var_psi' = q_psi (per metre): the yaw walk's
            # lever arm makes the position variance grow like d^3 / 3 (pose_sensor model)
            var_x, var_y, var_yaw = self._var.tolist()  # Python floats: the same sums, faster
            self._cov_p_yaw += var_yaw * ds
            grow = (spec.drift_per_m**2 + 2.0 * self._cov_p_yaw) * ds
            self._var[:] = (var_x + grow, var_y + grow, var_yaw + spec.yaw_drift_rad_per_m**2 * ds)
        self._raw_robot = raw
        self._raw_history.add(reading.stamp_s, raw)

    # --- fiducials --------------------------------------------------------------------

    def expected_tags(self) -> list[Fiducial]:
        """Tags the estimate says are inside the camera's view now (cached while still)."""
        if not self._s.tags_enabled or self._raw_robot is None:
            return []
        pose = self.robot_pose
        cached = self._expected_cache
        if cached is not None and _same_place(cached[0], pose):
            return cached[1]
        tags = self.detector.expected(pose.compose(self._r_T_c1))
        self._expected_cache = (pose, tags)
        return tags

    def process_frame(self, frame: CameraFrame) -> list[TagFix]:
        """Detect the tags expected in this frame and apply their fixes."""
        if not self._s.tags_enabled or self._raw_robot is None:
            return []
        try:
            raw_then = self._raw_history.at(frame.stamp_s)
        except LookupError:
            return []
        g_T_c1 = self.g_T_o.compose(raw_then).compose(self._r_T_c1)
        expected = self.detector.expected(g_T_c1)
        self._frames += 1
        if not expected:
            if self.sigma_m > LOST_SIGMA_M and self._frames % LOST_SEARCH_EVERY == 0:
                # too uncertain to predict where a tag is: look for any, in the whole frame
                anywhere = self.detector.detect_anywhere(frame.image)
                return [self._apply(s, raw_then, frame.stamp_s) for s in anywhere]
            return []
        sightings = self.detector.detect(frame.image, g_T_c1, expected, uncertainty_m=self.sigma_m)
        found = {s.tag_id for s in sightings}
        if self.sigma_m <= MISSING_SIGMA_M:  # only a confident estimate can call a tag missing
            for tag in expected:
                if tag.id not in found:
                    self._note_unseen(tag.id)
        return [self._apply(s, raw_then, frame.stamp_s) for s in sightings]

    def _note_unseen(self, tag_id: int) -> None:
        count = self.expected_frames.get(tag_id, 0) + 1
        self.expected_frames[tag_id] = count
        if count >= self._s.tag_missing_frames:
            self.missing.add(tag_id)

    def _apply(self, sighting: TagSighting, raw_then: Pose2D, stamp_s: float) -> TagFix:
        """Yaw first (the tag's orientation), then the position from the tag's centre.

        A 15 cm tag's corners give its centre to a few millimetres but its yaw only to
        about a degree, which the lever arm to the robot (about 0.9 m) would turn into
        centimetres. So the position fix uses the filtered yaw:
        p_R = p_tag - Rot(psi) * R_p_tag, with R_p_tag the tag centre seen from R.
        """
        tag = self._tags[sighting.tag_id]
        g_T_tag = Pose2D(tag.x, tag.y, tag.yaw_rad)
        measured = g_T_tag.compose(sighting.c1_T_tag.inverse()).compose(self._r_T_c1.inverse())
        estimate = self.g_T_o.compose(raw_then)
        yaw_innov = wrap_angle(measured.yaw_rad - estimate.yaw_rad)
        yaw_gain = self._var[2] / (self._var[2] + self._s.tag_yaw_sigma_rad**2)
        yaw = wrap_angle(estimate.yaw_rad + yaw_gain * yaw_innov)
        yaw_var = (1.0 - yaw_gain) * self._var[2]
        r_T_tag = self._r_T_c1.compose(sighting.c1_T_tag)
        lever_m = math.hypot(r_T_tag.x_m, r_T_tag.y_m)
        at = Pose2D(0.0, 0.0, yaw).apply(np.array([[r_T_tag.x_m, r_T_tag.y_m]]))[0]
        position = np.array([tag.x - at[0], tag.y - at[1]])
        innov = position - np.array([estimate.x_m, estimate.y_m])
        sigma = self._s.tag_sigma_m + self._s.tag_sigma_per_m * sighting.distance_m
        noise = sigma**2 + lever_m**2 * yaw_var
        total = self._var[:2] + noise
        accepted = self._within_gate(innov, total)
        if accepted:
            gain = self._var[:2] / total
            corrected = Pose2D(
                estimate.x_m + gain[0] * innov[0], estimate.y_m + gain[1] * innov[1], yaw
            )
            self.g_T_o = rigid_offset(corrected, raw_then)
            self._var = np.array(
                [(1.0 - gain[0]) * self._var[0], (1.0 - gain[1]) * self._var[1], yaw_var]
            )
            self._cov_p_yaw *= (1.0 - yaw_gain) * (1.0 - float(gain.mean()))
            self.seen[sighting.tag_id] = stamp_s
            self.missing.discard(sighting.tag_id)
            self.expected_frames[sighting.tag_id] = 0
        fix = TagFix(
            sighting.tag_id,
            stamp_s,
            accepted,
            float(math.hypot(innov[0], innov[1])),
            yaw_innov,
            Pose2D(float(position[0]), float(position[1]), measured.yaw_rad),
        )
        self.fixes.append(fix)
        return fix

    def _within_gate(self, innov: FloatArray, total_var: FloatArray) -> bool:
        """Mahalanobis test on the position, with a floor for very confident estimates."""
        distance = math.hypot(float(innov[0]), float(innov[1]))
        if distance <= self._s.tag_gate_min_m:
            return True
        d2 = float(innov[0] ** 2 / total_var[0] + innov[1] ** 2 / total_var[1])
        return d2 <= self._s.tag_gate_sigmas**2

    def seen_near(self, xy: tuple[float, float], *, radius_m: float, since_s: float) -> int | None:
        """The tag nearest ``xy``, within ``radius_m`` (map positions), that gave an
        accepted fix at or after ``since_s``; None if there is none (a rejected fix
        never counts: that tag was moved or misread)."""
        best: tuple[float, int] | None = None
        for tag_id, t in self.seen.items():
            tag = self._tags[tag_id]
            distance_m = math.hypot(tag.x - xy[0], tag.y - xy[1])
            if t >= since_s and distance_m <= radius_m and (best is None or distance_m < best[0]):
                best = (distance_m, tag_id)
        return None if best is None else best[1]
