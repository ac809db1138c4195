"""The shared tracking pipeline: no-slip towing commands, limits, lane lost, stops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import DRIVE, L_V_M, arc_lane, run_lane, sample_waypoints, straight_lane

from protocol.geometry import Pose2D
from robot_agent.control.allocation import chair_pose_from_robot
from robot_agent.control.controllers import make_controller
from robot_agent.control.interface import CONTROLLER_NAMES, TrackingState
from robot_agent.control.tracker import LaneTracker
from robot_agent.settings import AgentSettings


def _tracker(name: str = "paper", mode: str = "towing", **overrides: float) -> LaneTracker:
    cfg = AgentSettings(**overrides)  # type: ignore[arg-type]
    return LaneTracker(
        make_controller(name, cfg),  # type: ignore[arg-type]
        cfg,
        mode=mode,  # type: ignore[arg-type]
        drive=DRIVE,
        l_v_m=L_V_M if mode == "towing" else 0.0,
    )


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_towing_commands_never_slip_even_when_the_wheels_saturate(controller: str) -> None:
    # a tight curve driven fast, so the wheel limit has to scale the twist down
    cfg = AgentSettings(towing_speed_max_mps=1.4, accel_lat_max_mps2=3.0, wheel_speed_margin=1.0)
    trace = run_lane(
        controller,  # type: ignore[arg-type]
        "towing",
        arc_lane(0.9, lead_in_m=1.5),
        lateral_m=0.1,
        yaw_offset_rad=math.radians(10.0),
        distance_m=4.0,
        settings=cfg,
    )
    slip = [abs(o.twist[1] - L_V_M * o.twist[2]) for o in trace.outputs]
    assert max(slip) <= 1e-12
    assert min(o.saturation_scale for o in trace.outputs) < 1.0, "the test must saturate"
    peak = max(float(np.max(np.abs(o.wheel_radps))) for o in trace.outputs)
    assert peak <= DRIVE.max_wheel_speed_radps + 1e-9


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_seat_lateral_acceleration_stays_within_the_limit(controller: str) -> None:
    trace = run_lane(
        controller,  # type: ignore[arg-type]
        "towing",
        arc_lane(0.7),
        lateral_m=0.15,
        yaw_offset_rad=math.radians(15.0),
        distance_m=5.0,
    )
    cfg = AgentSettings()
    lateral = [abs(o.twist[0] * o.twist[2]) for o in trace.outputs]  # v_w * omega_w
    assert max(lateral) <= cfg.accel_lat_max_mps2 + 1e-9
    assert max(lateral) > 0.3  # the curve is tight enough to need the limit
    # the speed-times-yaw-acceleration part of the lateral jerk stays within j_max
    omega = np.array([o.twist[2] for o in trace.outputs])
    speed = np.array([o.twist[0] for o in trace.outputs])
    lateral_jerk = np.abs(speed[1:] * np.diff(omega)) / cfg.control_dt_s
    assert float(np.max(lateral_jerk)) <= cfg.jerk_max_mps3 + 1e-6


def test_lane_lost_with_every_waypoint_used_stops_at_the_last_one() -> None:
    lane = straight_lane(3.0)
    trace = run_lane("paper", "towing", lane, distance_m=10.0, spacing_m=0.15)
    last = trace.outputs[-1]
    assert last.status == "lane_lost"
    assert float(np.max(np.abs(last.wheel_radps))) == 0.0
    wps, _ = sample_waypoints(*lane, 0.15)
    # the chair axle stops on the last waypoint's perpendicular line (3 mm tolerance)
    chair_x = 0.5 + trace.s_m[-1]
    assert chair_x == pytest.approx(float(wps[-1, 0]), abs=0.004)
    jerks = np.abs(np.diff([o.accel_mps2 for o in trace.outputs])) / 0.02
    assert float(np.max(jerks)) <= AgentSettings().jerk_max_mps3 + 1e-6


def test_no_waypoints_is_lane_lost_with_the_wheels_stopped() -> None:
    tracker = _tracker()
    robot = Pose2D(0.0, 0.0, 0.0)
    out = tracker.step(TrackingState(robot, chair_pose_from_robot(robot, L_V_M), 0.0), 0.02)
    assert out.status == "lane_lost"
    assert np.all(out.wheel_radps == 0.0)


def test_visual_servo_without_a_lane_observation_is_lane_lost() -> None:
    tracker = _tracker("visual-servo", "standalone")
    out = tracker.step(TrackingState(Pose2D(), None, 0.0), 0.02, lane=None)
    assert out.status == "lane_lost" and np.all(out.wheel_radps == 0.0)


def test_new_waypoints_after_lane_lost_resume_tracking() -> None:
    tracker = _tracker(mode="standalone")
    state = TrackingState(Pose2D(), None, 0.0)
    assert tracker.step(state, 0.02).status == "lane_lost"
    wps, yaws = sample_waypoints(*straight_lane(2.0), 0.15)
    tracker.set_waypoints(wps, yaws)
    out = tracker.step(state, 0.02)
    assert out.status == "tracking" and out.command.speed_mps > 0.0


@pytest.mark.parametrize("mode", ["towing", "standalone"])
def test_stops_at_a_requested_distance_within_5_mm(mode: str) -> None:
    trace = run_lane(
        "paper",
        mode,
        straight_lane(),
        lateral_m=0.05,
        distance_m=10.0,
        stop_at_m=2.0,  # type: ignore[arg-type]
    )
    assert trace.outputs[-1].status == "stopped"
    assert trace.s_m[-1] == pytest.approx(2.0, abs=0.005)
    statuses = [o.status for o in trace.outputs]
    assert "stopping" in statuses and statuses.index("stopping") < statuses.index("stopped")


def test_a_state_in_the_wrong_mode_is_refused() -> None:
    tracker = _tracker(mode="towing")
    with pytest.raises(ValueError, match="tracker is in towing mode but the state is standalone"):
        tracker.step(TrackingState(Pose2D(), None, 0.0), 0.02)


def test_bad_waypoints_and_missing_l_v_are_refused() -> None:
    tracker = _tracker(mode="standalone")
    with pytest.raises(ValueError, match="3 waypoints but 2 lane directions"):
        tracker.set_waypoints(np.zeros((3, 2)), np.zeros(2))
    cfg = AgentSettings()
    with pytest.raises(ValueError, match="towing needs the chair's l_v_m > 0"):
        LaneTracker(make_controller("paper", cfg), cfg, mode="towing", drive=DRIVE)
