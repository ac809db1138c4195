"""The lane-following loop against the simulator's Hardware: towing, standalone, lane lost.

These drive the real pipeline (rendered camera frames, the vision pipeline, the
drifting pose sensor) on the shipped test-course map; the truth comes from the
simulator, which the agent never sees.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from follower_kit import scripted_observation

from protocol.geometry import FloatArray, Pose2D, fillet_polyline, project_onto_polyline
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from robot_agent.control.hitch import HitchEstimator, straight_hitch
from robot_agent.hardware import CameraFrame, PixelFrame, PoseReading
from robot_agent.lane_follower import (
    LaneFollower,
    PathEnd,
    PoseHistory,
    StopAfterDistance,
    StopAtPoint,
)
from robot_agent.settings import AgentSettings
from robot_agent.vision import frames
from robot_agent.vision.lane_mask import LaneColor, calibrate
from robot_agent.vision.pipeline import LaneObservation
from robot_agent.vision.settings import VisionSettings
from sim.hardware import SimHardware
from sim.towing import CouplingFault
from sim.world import World

MAP_PATH = Path(__file__).resolve().parents[2] / "maps" / "test_courses.yaml"
CHAIR = WHEELCHAIR_CATALOG["standard-18"]


@pytest.fixture(scope="module")
def courses() -> HospitalMap:
    return load_map(MAP_PATH)


def _colour(hospital: HospitalMap, lane_id: str) -> LaneColor:
    rgb = {lane.color: lane.rgb for lane in hospital.lanes}
    colours = calibrate(rgb, max_margin=VisionSettings().hue_margin)  # type: ignore[arg-type]
    return colours[hospital.lane(lane_id).color]


def _dock(world: World, hw: SimHardware) -> None:
    """Reverse onto the chair until the stopper closes, expand until the pads load."""
    back = np.array([-1.0, -1.0, -1.0, -1.0]) * 0.08 / world.spec.drive.wheel_radius_m
    hw.set_wheel_speeds(back)
    for _ in range(600):
        world.step()
        if hw.read_dock().stopper_closed:
            break
    hw.set_wheel_speeds(np.zeros(4))
    world.run(0.3)
    hw.command_expander("expand")
    for _ in range(600):
        world.step()
        dock = hw.read_dock()
        if (dock.left_load_n + dock.right_load_n) / 2 >= world.spec.dock.load_threshold_n:
            break
    hw.command_expander("hold")
    world.step()


def _run(world: World, follower: LaneFollower, max_s: float) -> None:
    while world.t_s < max_s and not follower.done:
        follower.tick()
        world.run(follower_dt(follower))


def follower_dt(follower: LaneFollower) -> float:
    return 1.0 / follower.settings.control_rate_hz


@pytest.mark.slow
def test_tows_the_straight_course_and_stops_the_chair_at_the_station(courses: HospitalMap) -> None:
    start = next(s for s in courses.stations if s.name == "straight-start").pose
    end = next(s for s in courses.stations if s.name == "straight-end").pose
    world = World(courses, seed=3)
    robot = Pose2D(start.x + CHAIR.l_v_m + 0.10, start.y, 0.0)  # 10 cm to reverse onto the chair
    world.add_robot("r1", robot)
    world.place_wheelchair(CHAIR.name, Pose2D(start.x, start.y, 0.0), chair_id="c1")
    hw = SimHardware(world, "r1")
    _dock(world, hw)
    assert world.truth.towed_chair("r1") == "c1", world.events
    follower = LaneFollower(
        hw,
        world.spec,
        _colour(courses, "straight-red"),
        mode="towing",
        wheelchair=CHAIR,
        stop=StopAtPoint(end.x, end.y),
    )
    errors = []
    lateral = []
    while world.t_s < 40.0 and not follower.done:
        follower.tick()
        world.run(follower_dt(follower))
        errors.append(world.truth.cross_track_error_m("r1", "straight-red"))
        lateral.append(world.truth.motion("r1").lateral_accel_mps2)
    assert follower.status == "stopped"
    chair = world.truth.chair_pose("c1")
    # the stop is measured on drifting-pose waypoints: a few cm of T265 drift over 7 m
    assert math.hypot(chair.x_m - end.x, chair.y_m - end.y) < 0.10
    rms = float(np.sqrt(np.mean(np.square(errors[100:]))))
    assert rms < 0.01 and float(np.max(np.abs(errors))) < 0.03
    assert float(np.max(np.abs(lateral))) <= 0.5 + 0.05
    assert follower.lane_lost_events == 0
    assert not [e for e in world.events if type(e).__name__ == "CouplingFault"]


@pytest.mark.slow
def test_standalone_stops_where_the_tape_ends_and_reports_lane_lost(courses: HospitalMap) -> None:
    world = World(courses, seed=4)
    world.add_robot("r1", Pose2D(9.0, 3.0, 0.0))  # the straight tape ends at x = 12
    follower = LaneFollower(
        SimHardware(world, "r1"),
        world.spec,
        _colour(courses, "straight-red"),
        mode="standalone",
        stop=StopAfterDistance(10.0),  # further than the tape goes
    )
    _run(world, follower, 30.0)
    assert follower.status == "lane_lost" and follower.done
    assert follower.lane_lost_events == 1
    assert world.truth.robot_pose("r1").x_m == pytest.approx(12.0, abs=0.06)


class _StillHardware:
    """A robot standing still with a camera that delivers a frame every step."""

    def __init__(self, fps: float) -> None:
        self.t = 0.0
        self.period = 1.0 / fps
        self.seq = 0
        self.commands: list[np.ndarray] = []

    def now_s(self) -> float:
        return self.t

    def read_camera(self) -> CameraFrame | None:
        self.seq += 1
        return PixelFrame(np.zeros((4, 4, 3), np.uint8), self.t, self.seq)

    def read_pose(self) -> PoseReading:
        return PoseReading(Pose2D(1.0, 2.0, 0.0), self.t)

    def read_wheel_speeds(self) -> np.ndarray:
        return np.zeros(4)

    def set_wheel_speeds(self, wheel_radps: np.ndarray) -> None:
        self.commands.append(np.asarray(wheel_radps))


class _BlindPerception:
    calls = 0

    def process(self, image_bgr: np.ndarray, color: LaneColor) -> LaneObservation:
        self.calls += 1
        return scripted_observation(image_bgr, None)


def test_frames_are_processed_at_most_at_the_camera_rate_and_no_lane_means_searching() -> None:
    hw = _StillHardware(fps=100.0)
    blind = _BlindPerception()
    follower = LaneFollower(
        hw,  # type: ignore[arg-type]
        RobotSpec(),
        LaneColor.named("red"),
        mode="standalone",
        perception=blind,
        settings=AgentSettings(perception_latency_s=0.0),  # processed in the tick
    )
    for _ in range(100):  # one second at 100 Hz
        step = follower.tick()
        hw.t += 0.01
    assert 29 <= blind.calls <= 31  # camera_rate_hz = 30
    assert follower.frames_processed == blind.calls
    assert step.status == "searching" and not follower.done
    assert all(np.all(c == 0.0) for c in hw.commands)


def test_towing_needs_the_wheelchair_model() -> None:
    with pytest.raises(ValueError, match="towing needs the docked wheelchair model"):
        LaneFollower(_StillHardware(30.0), RobotSpec(), LaneColor.named("red"), mode="towing")  # type: ignore[arg-type]


def test_pose_history_interpolates_across_the_yaw_wrap() -> None:
    history = PoseHistory()
    history.add(0.0, Pose2D(0.0, 0.0, math.radians(179.0)))
    history.add(0.1, Pose2D(1.0, 0.0, math.radians(-179.0)))
    mid = history.at(0.05)
    assert mid.x_m == pytest.approx(0.5)
    assert abs(math.cos(mid.yaw_rad - math.pi)) == pytest.approx(1.0)
    assert history.at(-1.0).x_m == 0.0 and history.at(5.0).x_m == 1.0
    with pytest.raises(LookupError, match="no pose reading yet"):
        PoseHistory().at(0.0)


class _ScriptedPerception:
    """Sees the same waypoints (given in C1) in every frame."""

    def __init__(self, waypoints_c1: FloatArray) -> None:
        self.waypoints_c1 = waypoints_c1

    def process(self, image_bgr: np.ndarray, color: LaneColor) -> LaneObservation:
        return scripted_observation(image_bgr, self.waypoints_c1)


def _curving_lane_follower(*, use_prior: bool) -> tuple[LaneFollower, FloatArray, FloatArray]:
    """A towing follower at rest whose camera sees the straight lead-in of a lane that
    turns left (R 1.25 m) just beyond the view; the map lane is 2 cm off (drift)."""
    robot = RobotSpec()
    g_T_c1 = frames.g_T_c1(Pose2D(1.0, 2.0, 0.0), frames.c2_T_c1(robot))
    x0, y0 = g_T_c1.x_m, g_T_c1.y_m  # the camera looks along +x (yaw 0)
    lane_g = fillet_polyline(
        np.array([[x0 - 3.0, y0], [x0 + 2.25, y0], [x0 + 2.25, y0 + 4.0]]), [None, 1.25, None], 0.01
    )
    seen_g = np.column_stack([x0 + np.arange(0.3, 0.31 + 0.15 * 4, 0.15), np.full(5, y0)])
    hw = _StillHardware(30.0)
    follower = LaneFollower(
        hw,  # type: ignore[arg-type]
        robot,
        LaneColor.named("red"),
        mode="towing",
        wheelchair=CHAIR,
        perception=_ScriptedPerception(g_T_c1.inverse().apply(seen_g)),
        settings=AgentSettings(use_lane_prior=use_prior),
        lane_prior_g=lane_g + np.array([0.0, 0.02]),
    )
    _tick_until_a_frame_is_applied(follower, hw)
    return follower, lane_g, seen_g


def _tick_until_a_frame_is_applied(follower: LaneFollower, hw: _StillHardware) -> None:
    """Tick at 100 Hz until the first frame's observation arrives (its latency after)."""
    follower.tick()
    while follower.frames_processed == 0:
        assert hw.t < 1.0, "no observation applied within a second"
        hw.t += 0.01
        follower.tick()


def test_towing_continues_the_seen_lane_along_the_registered_map_prior() -> None:
    follower, lane_g, seen_g = _curving_lane_follower(use_prior=True)
    assert follower.lane_prior is not None and follower.lane_prior.registration is not None
    assert follower.lane_prior.registration.accepted
    path = follower.tracker.waypoints_g
    beyond = path[len(seen_g) :]
    # 2 m of prior beyond the last seen waypoint, through the arc the camera cannot see
    assert len(beyond) >= 12
    assert float(np.max(beyond[:, 1])) - seen_g[-1, 1] > 0.5
    # registered: on the lane the camera sees, not on the map's 2 cm offset copy
    errors = [abs(project_onto_polyline(lane_g, p)[0]) for p in beyond]
    assert max(errors) < 0.005


def test_without_the_prior_the_path_ends_where_the_camera_saw_the_lane() -> None:
    follower, _, seen_g = _curving_lane_follower(use_prior=False)
    assert follower.lane_prior is None
    np.testing.assert_allclose(follower.tracker.waypoints_g, seen_g, atol=1e-9)


def _crooked_tow(
    courses: HospitalMap, *, estimate_hitch: bool
) -> tuple[World, LaneFollower, FloatArray]:
    """Dock onto a chair parked 5 deg yawed about its casters, tow 4 m of the straight;
    returns the true slip speed of the chair's axle along itself at every tick."""
    start = next(s for s in courses.stations if s.name == "straight-start").pose
    world = World(courses, seed=5)
    world.add_robot("r1", Pose2D(start.x + CHAIR.l_v_m + 0.10, start.y, 0.0))
    yaw, c = math.radians(5.0), CHAIR.caster_offset_m
    mid_x = start.x + c  # the casters where a straight chair would have them
    world.place_wheelchair(
        CHAIR.name,
        Pose2D(mid_x - c * math.cos(yaw), start.y - c * math.sin(yaw), yaw),
        chair_id="c1",
    )
    hw = SimHardware(world, "r1")
    _dock(world, hw)
    assert world.truth.towed_chair("r1") == "c1", world.events
    follower = LaneFollower(
        hw,
        world.spec,
        _colour(courses, "straight-red"),
        mode="towing",
        wheelchair=CHAIR,
        stop=StopAfterDistance(4.0),
        hitch=HitchEstimator(straight_hitch(CHAIR.l_v_m), caster_offset_m=c)
        if estimate_hitch
        else None,
    )
    slip = []
    while world.t_s < 25.0 and not follower.done:
        follower.tick()
        world.run(follower_dt(follower))
        slip.append(world.truth.motion("r1").chair_slip_mps)
    return world, follower, np.abs(np.array(slip))


@pytest.mark.slow
def test_a_chair_gripped_crooked_tows_without_tearing_out_of_the_pads(
    courses: HospitalMap,
) -> None:
    world, follower, slip = _crooked_tow(courses, estimate_hitch=True)
    assert not [e for e in world.events if isinstance(e, CouplingFault)]
    assert follower.status == "stopped"
    assert follower.hitch is not None
    assert math.degrees(follower.hitch.yaw_rad) == pytest.approx(5.0, abs=1.0)
    # converged within the first metres: the second half of the tow hardly slips
    assert float(slip[len(slip) // 2 :].max()) < 0.01


@pytest.mark.slow
def test_a_crooked_chair_towed_as_if_straight_slides_its_axle(courses: HospitalMap) -> None:
    """What the hitch estimate removes: A c_w shoves the axle sideways at about
    v sin(5 deg), 5 cm/s at cruise, which tears the casters out within metres."""
    _world, follower, slip = _crooked_tow(courses, estimate_hitch=False)
    assert follower.hitch is None
    assert float(np.median(slip[len(slip) // 2 :])) > 0.03


def _tow_to_corner(courses: HospitalMap, *, end_at_vertex: bool) -> tuple[World, LaneFollower]:
    """Tow the left-90 course's 4 m lead-in towards its taped corner at (7, 17)."""
    start = next(s for s in courses.stations if s.name == "left-90-start").pose
    world = World(courses, seed=2)
    world.add_robot("r1", Pose2D(start.x + CHAIR.l_v_m + 0.10, start.y, 0.0))
    world.place_wheelchair(CHAIR.name, Pose2D(start.x, start.y, 0.0), chair_id="c1")
    hw = SimHardware(world, "r1")
    _dock(world, hw)
    follower = LaneFollower(
        hw,
        world.spec,
        _colour(courses, "left-90-red"),
        mode="towing",
        wheelchair=CHAIR,
        stop=StopAfterDistance(7.0 - start.x),
    )
    if end_at_vertex:
        follower.path_end = PathEnd(7.0, 17.0, 0.0)
    _run(world, follower, 30.0)
    return world, follower


@pytest.mark.slow
def test_a_path_end_on_a_taped_corner_stops_the_chair_on_the_vertex(
    courses: HospitalMap,
) -> None:
    """A transfer at a corner vertex: the chair stops on the node still facing along the
    entry (the lane it pivots onto leaves there), not rounded off along a virtual arc."""
    world, follower = _tow_to_corner(courses, end_at_vertex=True)
    assert follower.done
    chair = world.truth.chair_pose("c1")
    assert math.hypot(chair.x_m - 7.0, chair.y_m - 17.0) < 0.06, chair
    assert abs(math.degrees(chair.yaw_rad)) < 8.0, chair
    assert float(np.max(follower.tracker.waypoints_g[:, 0])) <= 7.0 + 0.03


@pytest.mark.slow
def test_without_a_path_end_the_chair_rounds_the_corner_off(courses: HospitalMap) -> None:
    """What the path end changes: the 0.5 m virtual arc takes the chair off the node,
    turned towards the corner's exit."""
    world, _ = _tow_to_corner(courses, end_at_vertex=False)
    chair = world.truth.chair_pose("c1")
    assert (
        math.hypot(chair.x_m - 7.0, chair.y_m - 17.0) > 0.15 or math.degrees(chair.yaw_rad) > 30.0
    )


def _tow_lane_out_of_view(courses: HospitalMap, *, guided: bool) -> tuple[World, LaneFollower]:
    """A chair 0.15 m beside the straight lane and yawed 25 deg away from it: the camera,
    1.15 m ahead of the axle, looks 0.6 m beside the tape. Tow 3 m."""
    world = World(courses, seed=4)
    yaw = math.radians(25.0)
    chair = Pose2D(3.0, 3.15, yaw)
    world.place_wheelchair(CHAIR.name, chair, chair_id="c1")
    world.add_robot("r1", chair.compose(Pose2D(CHAIR.l_v_m + 0.10, 0.0, 0.0)))
    hw = SimHardware(world, "r1")
    _dock(world, hw)
    assert world.truth.towed_chair("r1") == "c1", world.events
    follower = LaneFollower(
        hw,
        world.spec,
        _colour(courses, "straight-red"),
        mode="towing",
        wheelchair=CHAIR,
        stop=StopAfterDistance(3.0),
    )
    if guided:  # the map's lane ahead, as the mission hands it over after a lane loss
        follower.guide(np.column_stack([np.arange(3.0, 6.05, 0.1), np.full(31, 3.0)]))
    _run(world, follower, 20.0)
    return world, follower


@pytest.mark.slow
def test_a_towed_chair_guided_by_the_map_lane_brings_the_tape_back_into_view(
    courses: HospitalMap,
) -> None:
    world, follower = _tow_lane_out_of_view(courses, guided=True)
    assert follower.status == "stopped"
    assert follower.last_observation is not None and follower.last_observation.lane_found
    assert abs(world.truth.cross_track_error_m("r1", "straight-red")) < 0.03


@pytest.mark.slow
def test_without_a_guide_the_towed_chair_never_finds_the_tape(courses: HospitalMap) -> None:
    world, follower = _tow_lane_out_of_view(courses, guided=False)
    assert follower.status == "searching" and follower.frames_processed > 100
    assert world.truth.chair_pose("c1").x_m == pytest.approx(3.0, abs=0.05)
