"""Small floors for the traffic tests: one tape with spurs, chargers in a row."""

from __future__ import annotations

from protocol.hospital_map import HospitalMap, parse_map


def _lane(lane_id: str, color: str, points: list[tuple[float, float]]) -> dict[str, object]:
    return {"id": lane_id, "color": color, "rgb": [30, 90, 200], "path": [list(p) for p in points]}


def _station(name: str, kind: str, lane: str, x: float, y: float, yaw: float) -> dict[str, object]:
    return {"name": name, "kind": kind, "lane": lane, "pose": {"x": x, "y": y, "yaw_rad": yaw}}


def corridor_with_spurs() -> HospitalMap:
    """One blue tape (1, 2) - (19, 2); green spurs north at x = 5 and x = 15, a station on
    each; a destination at the tape's east end."""
    return parse_map(
        {
            "format_version": 1,
            "name": "corridor with spurs",
            "floor": {"size_m": [20.0, 10.0]},
            "lanes": [
                _lane("main", "blue", [(1.0, 2.0), (19.0, 2.0)]),
                _lane("spur-w", "green", [(5.0, 2.0), (5.0, 8.0)]),
                _lane("spur-e", "green", [(15.0, 2.0), (15.0, 8.0)]),
            ],
            "stations": [
                _station("North W", "destination", "spur-w", 5.0, 7.0, 1.5708),
                _station("North E", "destination", "spur-e", 15.0, 7.0, 1.5708),
                _station("East End", "destination", "main", 18.0, 2.0, 0.0),
            ],
        },
        "corridor-with-spurs",
    )


def chargers_in_a_row() -> HospitalMap:
    """One tape (1, 2) - (19, 2) ending in a dead end with two chargers in a row."""
    return parse_map(
        {
            "format_version": 1,
            "name": "chargers in a row",
            "floor": {"size_m": [20.0, 10.0]},
            "lanes": [_lane("main", "blue", [(1.0, 2.0), (19.0, 2.0)])],
            "stations": [
                _station("Lobby", "pickup", "main", 2.0, 2.0, 0.0),
                _station("Charger 1", "charger", "main", 13.0, 2.0, 0.0),
                _station("Charger 2", "charger", "main", 16.5, 2.0, 0.0),
            ],
        },
        "chargers-in-a-row",
    )


def tape_with_a_loop() -> HospitalMap:
    """Blue (1, 2) - (19, 2) and a red loop from it at x = 3 round to it at x = 15."""
    return parse_map(
        {
            "format_version": 1,
            "name": "tape with a loop",
            "floor": {"size_m": [20.0, 10.0]},
            "lanes": [
                _lane("main", "blue", [(1.0, 2.0), (19.0, 2.0)]),
                _lane("loop", "red", [(3.0, 2.0), (3.0, 6.0), (15.0, 6.0), (15.0, 2.0)]),
            ],
            "stations": [_station("East", "destination", "main", 18.0, 2.0, 0.0)],
        },
        "tape-with-a-loop",
    )


def corridor_with_bays() -> HospitalMap:
    """Blue (1, 2) - (25, 2) ending at East End (24, 2); a green spur north at x = 20 with
    two parking bays in a row on it, Bay 1 (20, 5) and Bay 2 (20, 8)."""
    return parse_map(
        {
            "format_version": 1,
            "name": "corridor with bays",
            "floor": {"size_m": [26.0, 11.0]},
            "lanes": [
                _lane("main", "blue", [(1.0, 2.0), (25.0, 2.0)]),
                _lane("bays", "green", [(20.0, 2.0), (20.0, 10.0)]),
            ],
            "stations": [
                _station("East End", "destination", "main", 24.0, 2.0, 0.0),
                _station("Bay 1", "depot", "bays", 20.0, 5.0, 1.5708),
                _station("Bay 2", "depot", "bays", 20.0, 8.0, 1.5708),
            ],
        },
        "corridor-with-bays",
    )


def loop_with_a_ward() -> HospitalMap:
    """Blue (1, 2) - (25, 2) with a red loop from it at x = 3 round to it at x = 15;
    past the loop on the blue tape, pickup Ward (17, 2), then Lab (20, 2), then charger East (24, 2)."""
    return parse_map(
        {
            "format_version": 1,
            "name": "loop with a ward",
            "floor": {"size_m": [26.0, 10.0]},
            "lanes": [
                _lane("main", "blue", [(1.0, 2.0), (25.0, 2.0)]),
                _lane("loop", "red", [(3.0, 2.0), (3.0, 6.0), (15.0, 6.0), (15.0, 2.0)]),
            ],
            "stations": [
                _station("Ward", "pickup", "main", 17.0, 2.0, 0.0),
                _station("Lab", "destination", "main", 20.0, 2.0, 0.0),
                _station("East", "charger", "main", 24.0, 2.0, 0.0),
            ],
        },
        "loop-with-a-ward",
    )
