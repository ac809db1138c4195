"""Turn-around areas in a map: room to turn a towed chair, on a lane, clear of walls."""

from __future__ import annotations

import math
from typing import Any

import pytest

from protocol.hospital_map import (
    TURNAROUND_LANE_TOLERANCE_M,
    TURNAROUND_MIN_RADIUS_M,
    MapError,
    parse_map,
)
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec

TYRE_M = 0.04  # [m] a main wheel's tyre beyond the track (robot_agent.mission.detour)
STOP_TOLERANCE_M = 0.05  # [m] MissionSettings.arrive_tolerance_m: a tow stops this close


def _problems(doc: dict[str, Any]) -> list[str]:
    with pytest.raises(MapError) as info:
        parse_map(doc, "tiny.yaml")
    return str(info.value).splitlines()[1:]


def test_a_turnaround_on_a_lane_loads(tiny_map: dict[str, Any]) -> None:
    tiny_map["turnarounds"] = [{"x": 7.0, "y": 2.9, "radius_m": 1.2}]
    (area,) = parse_map(tiny_map, "tiny.yaml").turnarounds
    assert (area.x, area.y, area.radius_m) == (7.0, 2.9, 1.2)


def test_the_minimum_radius_covers_every_catalog_chair_pivoting_about_its_axle() -> None:
    """The agent pivots a towed chair about its main axle: the farthest point of robot and
    chair from the axle, plus the area's lane tolerance and the tow's stop tolerance."""
    body = RobotSpec().drive
    swept = 0.0
    for m in WHEELCHAIR_CATALOG.values():
        robot_front = math.hypot(m.l_v_m + body.body_length_m / 2, body.body_width_m / 2)
        half_width = max(m.main_wheel_track_m / 2 + TYRE_M, m.seat_width_m / 2)
        chair_back = math.hypot(m.main_wheel_radius_m, half_width)
        swept = max(swept, robot_front, chair_back)
    assert swept == pytest.approx(1.036, abs=0.001)  # extra-wide-26's robot front corners
    needed = swept + TURNAROUND_LANE_TOLERANCE_M + STOP_TOLERANCE_M
    assert needed <= TURNAROUND_MIN_RADIUS_M < needed + 0.02


def test_too_small_a_turnaround_names_the_field_and_the_room_needed(
    tiny_map: dict[str, Any],
) -> None:
    tiny_map["turnarounds"] = [{"x": 7.0, "y": 2.9, "radius_m": 0.8}]
    assert _problems(tiny_map) == [
        "  turnarounds[0].radius_m: must be at least 1.15 m, the room a towed chair needs to "
        "turn around (got 0.8)"
    ]


def test_a_turnaround_off_every_lane_or_crossed_by_a_wall_is_refused(
    tiny_map: dict[str, Any],
) -> None:
    tiny_map["walls"] = [{"points": [[7.5, 0.5], [7.5, 2.0]]}]
    tiny_map["turnarounds"] = [
        {"x": 7.0, "y": 3.3, "radius_m": 1.2},
        {"x": 8.0, "y": 2.9, "radius_m": 1.2},
        {"x": 8.9, "y": 2.9, "radius_m": 1.2},
    ]
    # the wall's centreline passes hypot(0.5, 0.9) = 1.03 m from (8, 2.9), its face 0.075 m nearer
    assert _problems(tiny_map) == [
        "  turnarounds[0]: (7.0, 3.3) is 0.400 m from the nearest lane 'yellow-main'; a "
        "turn-around must be within 0.05 m of one",
        "  turnarounds[1]: wall 0 passes 0.95 m from (8.0, 2.9), inside the turn-around's 1.2 m",
        "  turnarounds[2]: the disc of 1.2 m around (8.9, 2.9) does not fit on the floor "
        "0..10.0 x 0..6.0 m",
    ]
