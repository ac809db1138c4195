"""Whole simulated rides that end facing the destination: round a loop, or by a turn-around.

Both floors are built here, with one tag beside each station. ``loop`` is the
routing tests' radiology loop made smaller: blue east along y = 6, red along
y = 2 from x = 3 to 11, linked by green stubs at both ends; radiology faces
west, so the chair must come in at red's east end (the short way in, from the
west end, would end a chair length off, facing east). ``corridor`` is one red
lane with a turn-around area at x = 18 east of the pickup, whose chair faces
east, and the destination west of the pickup facing west.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from harness.rides.runner import RideReport, RideRequest, RideRunner
from protocol.geometry import wrap_angle
from protocol.hospital_map import HospitalMap, parse_map
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from routing import plan_route

MODEL = "bariatric-22"  # the largest chair the Expander grips by default: the widest sweep
BODY = RobotSpec().drive
BODY_CORNERS = np.array(
    [(sx * BODY.body_length_m / 2, sy * BODY.body_width_m / 2) for sx in (-1, 1) for sy in (-1, 1)]
)  # [m] in R
RGB = {"red": [200, 30, 40], "blue": [25, 90, 200], "green": [40, 160, 70]}


def _lane(lane_id: str, color: str, path: list[list[float]]) -> dict[str, Any]:
    return {"id": lane_id, "color": color, "rgb": RGB[color], "path": path}


def _station(name: str, kind: str, lane: str, x: float, y: float, yaw: float) -> dict[str, Any]:
    return {"name": name, "kind": kind, "lane": lane, "pose": {"x": x, "y": y, "yaw_rad": yaw}}


def _tag(i: int, x: float, y: float, yaw: float) -> dict[str, Any]:
    """The shipped maps' tag: 0.9 m ahead of the docking pose, 0.27 m to the left."""
    c, s = math.cos(yaw), math.sin(yaw)
    return {"id": i, "x": round(x + 0.9 * c - 0.27 * s, 3), "y": round(y + 0.9 * s + 0.27 * c, 3)}


def loop() -> HospitalMap:
    stations = [
        ("depot", "depot", "blue-main", 1.8, 6.0, 0.0),
        ("ward-1", "pickup", "blue-main", 5.0, 6.0, 0.0),
        ("radiology", "destination", "red-radiology", 6.0, 2.0, math.pi),
    ]
    return parse_map(
        {
            "format_version": 1,
            "name": "radiology loop",
            "floor": {"size_m": [14.0, 8.0]},
            "lanes": [
                _lane("blue-main", "blue", [[1, 6], [13, 6]]),
                _lane("green-west", "green", [[3, 6], [3, 2]]),
                _lane("green-east", "green", [[11, 6], [11, 2]]),
                _lane("red-radiology", "red", [[3, 2], [11, 2]]),
            ],
            "stations": [_station(*st) for st in stations],
            "fiducials": [_tag(i, *st[3:]) for i, st in enumerate(stations)],
        },
        "loop.yaml",
    )


def corridor() -> HospitalMap:
    stations = [
        ("depot", "depot", "red", 3.0, 6.0, 0.0),
        ("ward", "pickup", "red", 10.0, 6.0, 0.0),
        ("xray", "destination", "red", 6.0, 6.0, math.pi),
    ]
    return parse_map(
        {
            "format_version": 1,
            "name": "turn-around corridor",
            "floor": {"size_m": [30.0, 12.0]},
            "lanes": [_lane("red", "red", [[1, 6], [29, 6]])],
            "stations": [_station(*st) for st in stations],
            "fiducials": [_tag(i, *st[3:]) for i, st in enumerate(stations)],
            "turnarounds": [{"x": 18.0, "y": 6.0, "radius_m": 1.2}],
        },
        "corridor.yaml",
    )


def _ride(hospital: HospitalMap, pickup: str, destination: str, seed: int) -> RideReport:
    request = RideRequest(
        pickup=pickup, destination=destination, robot_start="depot", wheelchair=MODEL, seed=seed
    )
    return RideRunner(hospital, request, record=True).run()


def _undock_yaw_error_deg(report: RideReport, yaw_rad: float) -> float:
    row = next(row for phase, row in report.rows if phase == "undocking")
    return abs(math.degrees(wrap_angle(row.true_robot.yaw_rad - yaw_rad)))


@pytest.mark.slow
def test_a_ride_round_the_loop_ends_on_the_docking_pose_facing_its_yaw() -> None:
    hospital = loop()
    towing = plan_route(hospital, "ward-1", "radiology", mode="towing")
    assert [(leg.lane_id, leg.direction) for leg in towing.legs][-1] == ("red-radiology", -1)
    report = _ride(hospital, "ward-1", "radiology", seed=3)
    assert report.completed, report.reason
    assert report.stop_error_m is not None and report.stop_error_m < 0.03
    assert _undock_yaw_error_deg(report, math.pi) < 3.0


@pytest.mark.slow
def test_a_ride_through_a_turnaround_pivots_the_chair_on_the_spot_inside_the_area() -> None:
    hospital = corridor()
    towing = plan_route(hospital, "ward", "xray", mode="towing")
    assert [leg.direction for leg in towing.legs] == [1, -1] and len(towing.turnarounds) == 1
    report = _ride(hospital, "ward", "xray", seed=1)
    assert report.completed, report.reason
    assert report.stop_error_m is not None and report.stop_error_m < 0.03
    assert _undock_yaw_error_deg(report, math.pi) < 3.0
    # the half turn: rows near the area with the robot heading neither east nor west
    turning = [
        row
        for phase, row in report.rows
        if phase == "towing"
        and abs(row.true_robot.x_m - 18.0) < 1.5
        and 0.2 < abs(wrap_angle(row.true_robot.yaw_rad)) < math.pi - 0.2
    ]
    assert len(turning) > 100  # about 9 s at 0.3 rad/s, 50 Hz rows
    axles = np.array([(row.true_chair.x_m, row.true_chair.y_m) for row in turning])
    assert np.linalg.norm(axles - [18.0, 6.0], axis=1).max() < 0.05  # on the spot
    corners = np.vstack([row.true_robot.apply(BODY_CORNERS) for row in turning])
    swept = float(np.linalg.norm(corners - [18.0, 6.0], axis=1).max())
    reach = math.hypot(
        WHEELCHAIR_CATALOG[MODEL].l_v_m + BODY.body_length_m / 2, BODY.body_width_m / 2
    )
    assert swept == pytest.approx(reach, abs=0.05)
    assert swept < hospital.turnarounds[0].radius_m
    assert max(abs(row.jerk_mps3) for row in turning) < 0.5  # the seat turns gently
