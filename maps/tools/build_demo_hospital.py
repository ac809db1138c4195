"""The demo hospital: a 50 x 34 m floor around one east-west corridor.

Plan (metres, origin at the south-west corner)::

    y=33.5 +-----------+--------------+--------------+--------------+
           |           | ward-a       | ward-b       | depot        |
           |           |   green      |   purple     |  4 bays      |
    y=19   |  lobby    +--door--------+--door--------+--door--------+
           |  red      |  main corridor: 2-3 tapes side by side      |
    y=15   |  blue     +--door--------+--door--------+--door--------+
           |  yellow   | radiology    | lab          | cardiology   |
           |           |   red        |   blue       |   yellow     |
    y=0.5  +-entrance--+--------------+--------------+--------------+
          x=0.5       12            24/25.5        32/38          49.5

Each department has the colour of the tape that leads there: red to radiology, blue
to the lab, yellow to cardiology. They leave the lobby as a bundle of three tapes
that curve into the corridor and split off one by one at T-junctions (90 degree
taped corners). The ward lines (green, purple) join the bundle from the north and
run with it to the depot, so every station reaches every other one by following a
tape and stepping across to a neighbour 0.10 m away where two run side by side.
"""

from __future__ import annotations

from typing import Any

from protocol.hospital_map import StationKind

from .mapgen import SPACING_M, MapBuilder, V, offset_path

FLOOR_M = (50.0, 34.0)
OUTER = 0.5  # [m] outer walls stand this far inside the floor edge
CORRIDOR_SOUTH_Y, CORRIDOR_NORTH_Y = 15.0, 19.0  # [m] corridor walls
BUNDLE_Y = 16.9  # [m] the blue tape in the corridor; slot k lies at BUNDLE_Y + k * SPACING_M
LOBBY_X = 6.0  # [m] the blue tape running north through the lobby
LOBBY_CURVE_R = 2.0  # [m] blue's arc from the lobby into the corridor
LOBBY_EAST_X = 12.0  # [m] lobby wall; the corridor opens there
DOOR_M = 2.0  # [m] door width
SOUTH_DOORS = {"radiology": 18.0, "lab": 28.0, "cardiology": 38.0}  # [m] door centres x
NORTH_DOORS = {"ward-a": 20.0, "ward-b": 31.0, "depot": 42.05}
PURPLE_START_X = 37.4  # [m] ward-b's tape starts here, 0.6 m from the depot wall (x = 38)

# corridor slot of each tape, south (-1) to north (+3): a tape leaving southwards
# must be the southernmost one left at its door, one joining from the north the northernmost
SLOT = {"red": -1, "blue": 0, "yellow": 1, "green": 2, "purple": 3}


def slot_y(color: str) -> float:
    return round(BUNDLE_Y + SLOT[color] * SPACING_M, 4)


def lobby_bundle(color: str) -> list[V]:
    """The lobby part of a lobby tape: north from the entrance, arc east into the corridor."""
    reference = [
        V(LOBBY_X, 2.0),
        V(LOBBY_X, BUNDLE_Y, LOBBY_CURVE_R),
        V(LOBBY_EAST_X, BUNDLE_Y),
    ]
    return offset_path(reference, SLOT[color] * SPACING_M)[:-1]


def add_lanes(b: MapBuilder) -> None:
    red_x, blue_x, yellow_x = SOUTH_DOORS.values()
    b.lane(
        "red-radiology",
        "red",
        [*lobby_bundle("red"), V(red_x, slot_y("red")), V(red_x, 8.0), V(13.5, 8.0)],
    )
    b.lane("blue-lab", "blue", [*lobby_bundle("blue"), V(blue_x, slot_y("blue")), V(blue_x, 3.5)])
    b.lane(
        "yellow-cardiology",
        "yellow",
        [
            *lobby_bundle("yellow"),
            V(yellow_x, slot_y("yellow")),
            V(yellow_x, 9.0, 1.5),
            V(44.0, 9.0),
        ],
    )
    # the ward lines turn north into the depot together: green outside, purple inside the turn
    green_x, purple_x = NORTH_DOORS["depot"] + 0.05, NORTH_DOORS["depot"] - 0.05
    ward_a, ward_b = NORTH_DOORS["ward-a"], NORTH_DOORS["ward-b"]
    b.lane(
        "green-ward-a",
        "green",
        [
            V(14.0, 29.0),
            V(ward_a, 29.0),
            V(ward_a, slot_y("green")),
            V(green_x, slot_y("green")),
            V(green_x, 21.5),
            V(47.5, 21.5),
        ],
    )
    b.lane(
        "purple-ward-b",
        "purple",
        [
            V(PURPLE_START_X, 29.0),
            V(ward_b, 29.0),
            V(ward_b, slot_y("purple")),
            V(purple_x, slot_y("purple")),
            V(purple_x, 25.0),
            V(47.5, 25.0),
        ],
    )
    # depot bays: each new tape starts beside the last one (a transfer), west of it,
    # and turns east after the tapes east of it have turned, so no two tapes cross
    yellow_bay_x, red_bay_x = purple_x - SPACING_M, purple_x - 2 * SPACING_M
    b.lane("yellow-depot", "yellow", [V(yellow_bay_x, 20.0), V(yellow_bay_x, 28.5), V(47.5, 28.5)])
    b.lane("red-depot", "red", [V(red_bay_x, 26.0), V(red_bay_x, 31.5), V(47.5, 31.5)])


Row = tuple[str, str, tuple[float, float], str]  # name, lane, (x, y) [m], area


def _stations(b: MapBuilder, kind: StationKind, rows: list[Row], *, reverse: bool = False) -> None:
    for name, lane, at, area in rows:
        b.station(name, kind, lane, at, area=area, reverse=reverse)


def add_stations(b: MapBuilder) -> None:
    pickups: list[Row] = [
        ("lobby-1", "red-radiology", (6.1, 4.5), "lobby"),
        ("lobby-2", "blue-lab", (6.0, 8.0), "lobby"),
        ("lobby-3", "yellow-cardiology", (5.9, 11.5), "lobby"),
        ("ward-a-1", "green-ward-a", (16.5, 29.0), "ward-a"),
        ("ward-a-2", "green-ward-a", (20.0, 24.0), "ward-a"),
        ("ward-b-1", "purple-ward-b", (33.5, 29.0), "ward-b"),
        ("ward-b-2", "purple-ward-b", (31.0, 24.0), "ward-b"),
    ]
    destinations: list[Row] = [
        ("radiology-1", "red-radiology", (18.0, 12.0), "radiology"),
        ("radiology-2", "red-radiology", (15.5, 8.0), "radiology"),
        ("lab-1", "blue-lab", (28.0, 10.5), "lab"),
        ("lab-2", "blue-lab", (28.0, 6.0), "lab"),
        ("cardiology-1", "yellow-cardiology", (38.0, 12.5), "cardiology"),
        ("cardiology-2", "yellow-cardiology", (41.5, 9.0), "cardiology"),
    ]
    _stations(b, "pickup", pickups)
    _stations(b, "destination", destinations)
    b.station("charger-1", "charger", "green-ward-a", (45.5, 21.5), area="depot")
    b.station("charger-2", "charger", "purple-ward-b", (45.5, 25.0), area="depot")
    b.station("charger-3", "charger", "yellow-depot", (45.5, 28.5), area="depot")
    b.station("depot", "depot", "red-depot", (45.5, 31.5), area="depot")


def add_waiting_bays(b: MapBuilder) -> None:
    """Thirteen more pickups, so a fleet of twenty can each hold a ride at once:
    on the straight parts of the lobby and ward lanes, 1.75-2.5 m from their neighbours.
    Like every pickup they face the way out: every destination lies ahead, towards the
    corridor (a department's pickup would have some of its own department behind it,
    and a towing robot does not turn round)."""
    bays: list[Row] = [
        ("lobby-4", "yellow-cardiology", (5.9, 6.25), "lobby"),
        ("lobby-5", "red-radiology", (6.1, 9.75), "lobby"),
        ("lobby-6", "blue-lab", (6.0, 13.25), "lobby"),
        ("ward-a-3", "green-ward-a", (18.5, 29.0), "ward-a"),
        ("ward-a-4", "green-ward-a", (20.0, 25.75), "ward-a"),
        ("ward-a-5", "green-ward-a", (20.0, 21.5), "ward-a"),
        ("ward-a-6", "green-ward-a", (20.0, 19.5), "ward-a"),
        ("ward-a-7", "green-ward-a", (20.0, 27.5), "ward-a"),
        ("ward-b-3", "purple-ward-b", (31.0, 25.75), "ward-b"),
        ("ward-b-4", "purple-ward-b", (31.0, 21.5), "ward-b"),
        ("ward-b-5", "purple-ward-b", (31.0, 19.5), "ward-b"),
        ("ward-b-6", "purple-ward-b", (31.0, 27.5), "ward-b"),
        ("ward-b-7", "purple-ward-b", (PURPLE_START_X - 2.1, 29.0), "ward-b"),
    ]
    _stations(b, "pickup", bays)


def _wall_with_doors(b: MapBuilder, y: float, x0: float, x1: float, doors: list[float]) -> None:
    """An east-west wall from x0 to x1 with a DOOR_M gap centred on each door x."""
    edges = [x0]
    for x in sorted(doors):
        edges += [x - DOOR_M / 2, x + DOOR_M / 2]
    edges.append(x1)
    for a, c in zip(edges[::2], edges[1::2], strict=True):
        b.wall((a, y), (c, y))


def add_walls_and_areas(b: MapBuilder) -> None:
    w, h = FLOOR_M[0] - OUTER, FLOOR_M[1] - OUTER
    ys, yn = CORRIDOR_SOUTH_Y, CORRIDOR_NORTH_Y
    b.wall((3.5, OUTER), (OUTER, OUTER), (OUTER, h), (w, h), (w, OUTER), (8.5, OUTER))  # entrance
    _wall_with_doors(b, ys, LOBBY_EAST_X, w, list(SOUTH_DOORS.values()))
    _wall_with_doors(b, yn, LOBBY_EAST_X, w, list(NORTH_DOORS.values()))
    b.wall((LOBBY_EAST_X, OUTER), (LOBBY_EAST_X, ys))
    b.wall((LOBBY_EAST_X, yn), (LOBBY_EAST_X, h))
    for x in (24.0, 32.0):
        b.wall((x, OUTER), (x, ys))
    for x in (25.5, 38.0):
        b.wall((x, yn), (x, h))
    b.area("lobby", "lobby", OUTER, OUTER, LOBBY_EAST_X, h)
    b.area("main-corridor", "corridor", LOBBY_EAST_X, ys, w, yn)
    b.area("radiology", "radiology", LOBBY_EAST_X, OUTER, 24.0, ys)
    b.area("lab", "lab", 24.0, OUTER, 32.0, ys)
    b.area("cardiology", "cardiology", 32.0, OUTER, w, ys)
    b.area("ward-a", "ward", LOBBY_EAST_X, yn, 25.5, h)
    b.area("ward-b", "ward", 25.5, yn, 38.0, h)
    b.area("depot", "depot", 38.0, yn, w, h)


def build() -> dict[str, Any]:
    b = MapBuilder("TowFleet demo hospital", size_m=FLOOR_M, seed=7)
    add_walls_and_areas(b)
    add_lanes(b)
    add_stations(b)
    b.lay_tags()  # the first floor plan's tags keep their ids and places
    add_waiting_bays(b)
    return b.build()
