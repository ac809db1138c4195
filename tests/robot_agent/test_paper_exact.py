"""``AgentSettings.paper_exact()``: Algorithm 1 as published, each addition of ours off.

The settings are checked field by field, and each addition by what it does: a held
waypoint survives a new image only with waypoint memory, the paper's advance rule
targets the first waypoint ahead, and without the speed profile the chair keeps its
cruise speed into an arc.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from follower_kit import scripted_observation

from protocol.geometry import FloatArray, Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, MecanumSpec, RobotSpec
from robot_agent.control.allocation import robot_pose_from_chair
from robot_agent.control.controllers import make_controller
from robot_agent.control.image_line import SeenLine
from robot_agent.control.interface import TrackingState
from robot_agent.control.tracker import LaneTracker
from robot_agent.hardware import CameraFrame, PixelFrame, PoseReading
from robot_agent.lane_follower import LaneFollower
from robot_agent.settings import PAPER_EXACT, AgentSettings
from robot_agent.vision import frames
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation

CHAIR = WHEELCHAIR_CATALOG["standard-18"]
ROBOT_POSE = Pose2D(1.0, 2.0, 0.0)


def test_the_paper_profile_turns_every_addition_off() -> None:
    paper, ours = AgentSettings.paper_exact(), AgentSettings()
    assert paper.waypoint_memory is False and ours.waypoint_memory is True
    assert paper.use_lane_prior is False and ours.use_lane_prior is True
    assert paper.curve_prediction_m == 0.0 and ours.curve_prediction_m == 1.5
    assert paper.towing_advance_lookahead_m == 0.0 and ours.towing_advance_lookahead_m == 0.4
    assert paper.standalone_advance_lookahead_m == 0.0
    assert paper.speed_profile is False and ours.speed_profile is True
    assert paper.corner_release == "paper" and ours.corner_release == "guarded"
    assert paper.towing_controller == "paper" and paper.standalone_controller == "paper"
    # nothing else differs: the slips DESIGN.md corrects stay corrected
    differing = {k for k in AgentSettings.model_fields if getattr(paper, k) != getattr(ours, k)}
    assert differing <= set(PAPER_EXACT)
    assert paper.blend_distance_m == ours.blend_distance_m  # k = tanh(|d| / d_0)


def test_one_addition_goes_back_on_over_the_paper_profile() -> None:
    paper = AgentSettings.paper_exact(waypoint_memory="true", control_rate_hz=50.0)
    assert paper.waypoint_memory is True and paper.control_rate_hz == 50.0
    assert paper.use_lane_prior is False  # the rest stays as published


class _StillHardware:
    """A robot standing still whose camera delivers a frame every 10 ms step."""

    def __init__(self) -> None:
        self.t = 0.0
        self.seq = 0

    def now_s(self) -> float:
        return self.t

    def read_camera(self) -> CameraFrame | None:
        self.seq += 1
        return PixelFrame(np.zeros((4, 4, 3), np.uint8), self.t, self.seq)

    def read_pose(self) -> PoseReading:
        return PoseReading(ROBOT_POSE, self.t)

    def read_wheel_speeds(self) -> np.ndarray:
        return np.zeros(4)

    def set_wheel_speeds(self, wheel_radps: np.ndarray) -> None:
        pass


class _TwoViews:
    """The first frame sees the lane from 0.3 m ahead of the camera, every later frame
    from 0.6 m (as if the near stretch had slid out of view)."""

    def __init__(self) -> None:
        self.calls = 0

    def process(self, image_bgr: np.ndarray, color: LaneColor) -> LaneObservation:
        self.calls += 1
        start = 0.3 if self.calls == 1 else 0.6
        return scripted_observation(image_bgr, _line_c1(start))


def _line_c1(start_m: float) -> FloatArray:
    return np.column_stack([start_m + 0.1 * np.arange(5), np.zeros(5)])


def _path_after_two_views(settings: AgentSettings) -> tuple[FloatArray, FloatArray]:
    """(the follower's path after both views, the second view's waypoints in G)."""
    robot = RobotSpec()
    hw, vision = _StillHardware(), _TwoViews()
    follower = LaneFollower(
        hw,  # type: ignore[arg-type]
        robot,
        LaneColor.named("red"),
        mode="towing",
        wheelchair=CHAIR,
        perception=vision,
        settings=settings,
    )
    while follower.frames_processed < 2:
        assert hw.t < 1.0, "two observations not applied within a second"
        follower.tick()
        hw.t += 0.01
    g_T_c1 = frames.g_T_c1(ROBOT_POSE, frames.c2_T_c1(robot))
    return follower.tracker.waypoints_g, g_T_c1.apply(_line_c1(0.6))


def test_without_waypoint_memory_each_image_replaces_the_held_waypoints() -> None:
    path, second_g = _path_after_two_views(AgentSettings.paper_exact())
    np.testing.assert_allclose(path, second_g, atol=1e-9)


def test_with_waypoint_memory_the_near_waypoints_of_the_first_image_are_held() -> None:
    path, second_g = _path_after_two_views(AgentSettings.paper_exact(waypoint_memory=True))
    held = path[: len(path) - len(second_g)]
    assert len(held) == 3  # 0.3, 0.4 and 0.5 m ahead of the camera, no longer in view
    assert float(np.max(held[:, 0])) < float(second_g[0, 0]) - 0.05
    np.testing.assert_allclose(path[-len(second_g) :], second_g, atol=1e-9)


def _tracker(settings: AgentSettings) -> LaneTracker:
    return LaneTracker(
        make_controller("paper", settings),
        settings,
        mode="towing",
        drive=MecanumSpec(),
        l_v_m=CHAIR.l_v_m,
    )


def _chair_state(chair: Pose2D, speed_mps: float = 0.0) -> TrackingState:
    return TrackingState(robot_pose_from_chair(chair, CHAIR.l_v_m), chair, speed_mps)


@pytest.mark.parametrize(("settings", "first_target_m"), [
    (AgentSettings.paper_exact(), 0.1),  # the first waypoint ahead: |psi_2 - psi_1| < pi/2
    (AgentSettings(), 0.4),  # ours: waypoints nearer than the 0.4 m look-ahead are passed
])  # fmt: skip
def test_the_advance_rule_picks_the_target_waypoint(
    settings: AgentSettings, first_target_m: float
) -> None:
    tracker = _tracker(settings)
    xs = 0.1 * np.arange(1, 11)
    tracker.set_waypoints(np.column_stack([xs, np.zeros(10)]), np.zeros(10))
    out = tracker.step(_chair_state(Pose2D(0.0, 0.0, 0.0)), 0.01)
    assert xs[out.target_index] == pytest.approx(first_target_m)


def _speed_into_an_arc(settings: AgentSettings) -> float:
    """The planned speed after 3 s with the chair held on a 0.5 m arc after a straight."""
    tracker = _tracker(settings)
    straight = np.column_stack([np.arange(0.0, 2.0, 0.05), np.zeros(40)])
    angles = np.linspace(0.0, math.pi / 2, 16)[1:]
    arc = np.column_stack([2.0 + 0.5 * np.sin(angles), 0.5 - 0.5 * np.cos(angles)])
    yaws = np.concatenate([np.zeros(40), angles])
    tracker.set_waypoints(np.vstack([straight, arc]), yaws)
    chair = Pose2D(2.0 + 0.5 * math.sin(0.3), 0.5 - 0.5 * math.cos(0.3), 0.3)
    for _ in range(300):
        out = tracker.step(_chair_state(chair, tracker.speed_mps), 0.01)
    assert out.status == "tracking"
    return tracker.speed_mps


def test_without_the_speed_profile_the_chair_keeps_its_cruise_speed_before_an_arc() -> None:
    paper = AgentSettings.paper_exact()
    assert _speed_into_an_arc(paper) == pytest.approx(paper.towing_speed_max_mps, abs=1e-6)
    ours = AgentSettings()
    limit = math.sqrt(ours.accel_lat_max_mps2 * ours.lateral_plan_fraction / 2.0)  # kappa 2
    assert limit < ours.towing_speed_max_mps - 0.1
    assert _speed_into_an_arc(ours) <= limit + 1e-3
    assert _speed_into_an_arc(AgentSettings.paper_exact(speed_profile=True)) <= limit + 1e-3


def _scheduled_tracker(settings: AgentSettings, *, schedule: bool) -> LaneTracker:
    return LaneTracker(
        make_controller(settings.towing_controller, settings),
        settings,
        mode="towing",
        drive=MecanumSpec(),
        l_v_m=CHAIR.l_v_m,
        schedule=schedule,
    )


SCHEDULED = AgentSettings(tight_arc_controller="pure-pursuit")
LINE = AgentSettings(image_line_on_straights=True)


def _steer_on(
    path: FloatArray,
    settings: AgentSettings,
    *,
    schedule: bool,
    tape_right_of_robot_m: float = 0.02,
) -> float:
    """The yaw rate per metre driven with the chair 1 cm left of the start of ``path``
    and the image showing a straight tape ``tape_right_of_robot_m`` right of the robot
    centre, along the robot's heading."""
    tracker = _scheduled_tracker(settings, schedule=schedule)
    yaws = np.arctan2(*np.gradient(path, axis=0).T[::-1])
    tracker.set_waypoints(path, yaws)
    line = SeenLine(0.5, -tape_right_of_robot_m, 0.0)
    chair = Pose2D(float(path[0, 0]) - 0.05, float(path[0, 1]) + 0.01, float(yaws[0]))
    state = _chair_state(chair, 0.4)
    for _ in range(100):  # reach speed and settle the shaped yaw rate
        out = tracker.step(state, 0.01, seen_line=line)
    assert out.command.speed_mps > 0.05
    return out.command.yaw_rate_radps / out.command.speed_mps


def test_the_paper_profile_steers_on_its_waypoints_alone() -> None:
    paper = AgentSettings.paper_exact()
    assert paper.image_line_on_straights is False and paper.tight_arc_controller is None
    ours = AgentSettings()  # both opt-in for now (docs/control.md)
    assert ours.image_line_on_straights is False and ours.tight_arc_controller is None


def test_on_a_straight_in_view_the_schedule_steers_on_the_images_line() -> None:
    straight = np.column_stack([np.arange(0.0, 3.0, 0.1), np.zeros(30)])
    ours = LINE
    image = _steer_on(straight, ours, schedule=True)
    alone = _steer_on(straight, ours, schedule=False)
    # the image puts the axle 2 cm left of the tape, the waypoints 1 cm: the preview
    # law's omega / v = -k_psi atan(k_e e / k_psi) on each
    k_e, k_psi = ours.preview_lateral_gain_per_m2, ours.preview_heading_gain_per_m
    assert image == pytest.approx(-k_psi * math.atan(k_e * 0.02 / k_psi), rel=0.02)
    assert alone == pytest.approx(-k_psi * math.atan(k_e * 0.01 / k_psi), rel=0.02)
    # a tape 8 cm off the path (a route beside it, a transfer) is not the path: waypoints
    beside = _steer_on(straight, ours, schedule=True, tape_right_of_robot_m=0.08)
    assert beside == pytest.approx(alone, abs=1e-9)
    # the paper's profile has no schedule: its law alone either way
    paper = AgentSettings.paper_exact()
    paper_scheduled = _steer_on(straight, paper, schedule=True)
    assert paper_scheduled == pytest.approx(_steer_on(straight, paper, schedule=False), abs=1e-12)


def test_the_images_line_does_not_steer_where_the_path_ahead_bends() -> None:
    angles = np.linspace(0.0, math.pi / 4, 16)
    bend = np.column_stack([1.5 * np.sin(angles), 1.5 - 1.5 * np.cos(angles)])
    ours = LINE
    assert _steer_on(bend, ours, schedule=True) == pytest.approx(
        _steer_on(bend, ours, schedule=False), abs=1e-9
    )


def test_on_a_tight_arc_the_schedule_hands_the_steering_to_pure_pursuit() -> None:
    angles = np.linspace(0.0, math.pi / 2, 16)
    arc = np.column_stack([0.5 * np.sin(angles), 0.5 - 0.5 * np.cos(angles)])  # kappa 2
    ours = SCHEDULED
    scheduled = _steer_on(arc, ours, schedule=True)
    pursuit = _steer_on(
        arc, ours.model_copy(update={"towing_controller": "pure-pursuit"}), schedule=False
    )
    alone = _steer_on(arc, ours, schedule=False)
    assert scheduled == pytest.approx(pursuit, abs=1e-9)
    assert abs(scheduled - alone) > 0.01
