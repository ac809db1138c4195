"""Image-centre visual servoing: signs, the camera-frame observation, convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import run_lane, straight_lane

from robot_agent.control.interface import LaneObservation
from robot_agent.control.visual_servo import (
    lane_observation_from_waypoints,
    visual_servo_yaw_rate,
)

GAINS = {"offset_gain_per_m2": 2.5, "angle_gain_per_m": 0.6}


def test_a_lane_seen_left_of_centre_turns_the_robot_left() -> None:
    left = LaneObservation(ahead_m=0.3, offset_m=0.1, angle_rad=0.0)
    assert visual_servo_yaw_rate(left, 0.5, **GAINS) == pytest.approx(0.5 * 2.5 * 0.1)
    turned = LaneObservation(ahead_m=0.3, offset_m=0.0, angle_rad=-0.2)
    assert visual_servo_yaw_rate(turned, 0.5, **GAINS) == pytest.approx(0.5 * 0.6 * -0.2)
    assert visual_servo_yaw_rate(left, 0.0, **GAINS) == 0.0  # no turning on the spot


def test_observation_from_the_first_two_camera_frame_waypoints() -> None:
    pts = np.array([[0.25, 0.05], [0.40, 0.20], [0.55, 0.35]])
    obs = lane_observation_from_waypoints(pts)
    assert (obs.ahead_m, obs.offset_m) == pytest.approx((0.25, 0.05))
    assert obs.angle_rad == pytest.approx(math.pi / 4)


def test_observation_needs_two_points() -> None:
    with pytest.raises(ValueError, match=r"waypoints_c1 needs at least two .* shape \(1, 2\)"):
        lane_observation_from_waypoints(np.array([[0.3, 0.0]]))


@pytest.mark.parametrize("mode", ["towing", "standalone"])
def test_visual_servo_pulls_the_lane_back_to_the_image_centre(mode: str) -> None:
    trace = run_lane(
        "visual-servo",
        mode,
        straight_lane(),
        lateral_m=0.2,
        yaw_offset_rad=0.0,
        distance_m=4.0,  # type: ignore[arg-type]
    )
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    assert s[-1] >= 4.0
    assert float(np.max(np.abs(e[s >= 3.0]))) < 0.03
    assert float(np.max(-e)) < 0.05
