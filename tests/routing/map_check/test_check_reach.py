"""Rules on the lane graph: unreachable-station (a warning) and towing-yaw (an error)."""

from __future__ import annotations

import math

from check_maps import lane, station, with_parts

from routing.map_check import check_map

YELLOW = [235, 185, 20]


def test_a_pickup_on_a_tape_touching_nothing_is_a_warning_naming_it() -> None:
    island = lane("yellow-island", "yellow", YELLOW, [[2.0, 8.0], [9.0, 8.0]])
    hospital = with_parts(
        lanes=[island], stations=[station("island", "pickup", "yellow-island", 4.0, 8.0)]
    )
    [problem] = check_map(hospital).problems
    assert (problem.rule, problem.severity, problem.where.station) == (
        "unreachable-station",
        "warning",
        "island",
    )
    assert problem.message == (
        "pickup 'island' cannot be served: the tapes that reach it (yellow-island) lead to "
        "no depot or charger and no destination, so no robot comes to it and the dispatcher "
        "refuses its rides"
    )


def test_a_destination_facing_against_the_towed_arrival_is_an_error() -> None:
    hospital = with_parts(
        drop=("lab",), stations=[station("lab", "destination", "blue-main", 17.0, 2.0, math.pi)]
    )
    [problem] = [p for p in check_map(hospital).problems if p.rule == "towing-yaw"]
    assert problem.severity == "error" and problem.where.station == "lab"
    assert problem.message.startswith(
        "destination 'lab' faces 180 deg, but no towing route from 'lobby' arrives heading that way"
    )


def test_a_pickup_whose_rides_leave_behind_it_is_an_error() -> None:
    hospital = with_parts(
        drop=("lobby",), stations=[station("lobby", "pickup", "blue-main", 3.0, 2.0, math.pi)]
    )
    [problem] = [p for p in check_map(hospital).problems if p.rule == "towing-yaw"]
    assert problem.where.station == "lobby"
    assert "pickup 'lobby' faces 180 deg, but no towing route to 'lab' leaves it that way" in (
        problem.message
    )
