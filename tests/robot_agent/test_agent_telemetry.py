"""Telemetry for the dashboard: what a following robot holds, within the link's bounds."""

from __future__ import annotations

import base64
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from harness.trace import resolve_course
from protocol.agent_link import MAX_WAYPOINTS, encode_message, parse_message
from protocol.geometry import Pose2D
from protocol.hospital_map import load_map
from protocol.robot import RobotSpec
from robot_agent.lane_follower import LaneFollower
from robot_agent.telemetry import THUMB_WIDTH_PX, build_telemetry
from robot_agent.vision.lane_mask import LaneColor
from sim.hardware import SimHardware
from sim.world import World

COURSES = Path(__file__).resolve().parents[2] / "maps" / "test_courses.yaml"


def _following(
    seconds: float,
    course_name: str = "straight",
    *,
    until: Callable[[LaneFollower], bool] = lambda f: False,
) -> LaneFollower:
    hospital = load_map(COURSES)
    course = resolve_course(hospital, course=course_name)
    world = World(hospital, seed=1)
    world.add_robot("r1", course.start_pose())
    hw = SimHardware(world, "r1")
    lane = course.lane
    follower = LaneFollower(
        hw, RobotSpec(), LaneColor.from_rgb(lane.color, lane.rgb, hue_margin=10), mode="standalone"
    )
    ticks = round(follower.settings.control_dt_s / world.dt_s)
    for _ in range(round(seconds / follower.settings.control_dt_s)):
        follower.tick()
        for _ in range(ticks):
            world.step()
        if until(follower):
            break
    return follower


def test_an_idle_robot_sends_empty_telemetry() -> None:
    t = build_telemetry("r1", None)
    assert t.waypoints == [] and t.camera_jpeg_b64 is None and t.lane_mask_png_b64 is None


def test_a_following_robot_sends_waypoints_on_the_lane_and_thumbnails() -> None:
    follower = _following(1.5)
    t = build_telemetry("r1", follower)
    again = parse_message(encode_message(t))  # the link accepts it as sent
    assert again == t
    assert 3 <= len(t.waypoints) <= MAX_WAYPOINTS
    ys = np.array([p[1] for p in t.waypoints])
    lane_y = load_map(COURSES).lane("straight-red").path[0].y
    assert np.max(np.abs(ys - lane_y)) < 0.05  # held waypoints lie on the tape
    assert t.camera_jpeg_b64 is not None and t.lane_mask_png_b64 is not None
    jpeg = cv2.imdecode(np.frombuffer(base64.b64decode(t.camera_jpeg_b64), np.uint8), 1)
    mask = cv2.imdecode(np.frombuffer(base64.b64decode(t.lane_mask_png_b64), np.uint8), 0)
    assert jpeg is not None and mask is not None
    assert jpeg.shape[1] == THUMB_WIDTH_PX and mask.shape[1] == THUMB_WIDTH_PX
    assert float(np.mean(mask > 0)) > 0.02  # the followed tape shows in the mask


@pytest.mark.slow
def test_a_robot_in_a_corner_sends_the_virtual_arc_apart_from_its_waypoints() -> None:
    """left-90: tape (2, 17) -> (7, 17) -> (7, 22); the arc of r_arc = 0.5 m is tangent
    to both legs, so its centre is (6.5, 17.5) and it runs from (6.5, 17) to (7, 17.5)."""
    follower = _following(14.0, "left-90", until=lambda f: f.virtual_arc_g is not None)
    t = build_telemetry("r1", follower)
    assert t.virtual_arc, "no virtual arc while driving through the corner"
    assert parse_message(encode_message(t)) == t
    arc = np.array(t.virtual_arc)
    radius = np.linalg.norm(arc - np.array([6.5, 17.5]), axis=1)
    assert 3 <= len(arc) <= MAX_WAYPOINTS
    assert np.max(np.abs(radius - 0.5)) < 0.08  # on the fillet, within the pose/vision error
    assert (
        np.linalg.norm(arc[0] - [6.5, 17.0]) < 0.1 and np.linalg.norm(arc[-1] - [7.0, 17.5]) < 0.1
    )
    assert len(t.waypoints) > len(arc) // 4  # the waypoints still come as well


def test_points_go_out_in_the_map_frame_after_a_localisation_fix() -> None:
    """The follower steers in the drifting sensor frame O; a fix g_T_o = (0.3, -0.2, 0)
    moves every sent point by that much, and a quarter turn rotates them about G's origin."""
    follower = _following(1.5)
    in_o = np.array(build_telemetry("r1", follower).waypoints)
    shifted = np.array(build_telemetry("r1", follower, g_T_o=Pose2D(0.3, -0.2, 0.0)).waypoints)
    assert shifted == approx_points(in_o + np.array([0.3, -0.2]))
    turned = np.array(build_telemetry("r1", follower, g_T_o=Pose2D(0.0, 0.0, np.pi / 2)).waypoints)
    assert turned == approx_points(np.column_stack([-in_o[:, 1], in_o[:, 0]]))


def approx_points(points: np.ndarray) -> object:
    return pytest.approx(points, abs=2e-3)  # the link rounds to millimetres
