"""Rule straight-approach: 1.5 m of straight tape on a station's docking side."""

from __future__ import annotations

import math

from check_maps import NORTH, lane, station, with_parts

from routing.map_check import check_map

GREEN = [20, 150, 70]


def _problems(hospital):  # type: ignore[no-untyped-def]
    return [p for p in check_map(hospital).problems if p.rule == "straight-approach"]


def test_a_destination_just_past_a_corner_is_an_error_naming_it_and_its_lane() -> None:
    # the ward tape leaves the corridor northwards at x = 12; the destination sits
    # 0.8 m after the corner, so the chair towed in would still be turning
    ward = lane("green-ward", "green", GREEN, [[12.0, 2.1], [12.0, 9.0]])
    corner = lane("green-bend", "green", GREEN, [[5.0, 6.0], [10.0, 6.0], [10.0, 9.5]])
    hospital = with_parts(
        lanes=[ward, corner],
        stations=[station("ward-bed", "destination", "green-bend", 10.0, 6.8, NORTH)],
    )
    [problem] = _problems(hospital)
    assert problem.severity == "error" and problem.where.station == "ward-bed"
    assert problem.message == (
        "destination 'ward-bed' has 0.80 m of straight tape on lane 'green-bend' behind it, "
        "where it is towed in, up to a bend at (10.00, 6.00); docking needs 1.50 m"
    )


def test_a_pickup_facing_its_lane_end_is_an_error() -> None:
    # 1.0 m before the corridor's east end, facing east: no room ahead to align and tow off
    hospital = with_parts(stations=[station("late", "pickup", "blue-main", 18.0, 2.0)])
    [problem] = _problems(hospital)
    assert "pickup 'late' has 1.00 m of straight tape on lane 'blue-main' ahead of it" in (
        problem.message
    )
    assert "up to the lane's end at (19.00, 2.00)" in problem.message


def test_a_charger_needs_the_straight_on_one_side_only() -> None:
    near_end = station("end-charger", "charger", "blue-main", 18.5, 2.0, math.pi)
    assert not _problems(with_parts(stations=[near_end]))
