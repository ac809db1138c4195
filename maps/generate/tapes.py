"""The tapes and stations of a generated floor, in the plan's canonical frame.

A bundle of one to three parallel tapes (``SPACING_M`` apart) starts in the lobby,
straight or through a taped corner or arc, and runs east along the corridor. Each
of its tapes but the last leaves it, outermost first, at a taped corner (a
T-junction: the others go straight on) into a department; the last turns into
the depot, where the chargers stand in a row. The other rooms are reached by
spurs: tapes that run from beside the bundle's outermost tape, where a robot steps
across, through the room's door into it. Pickups sit in the lobby and the wards
facing the way rides leave, destinations in the departments facing the way rides
arrive; the towing search has the last word on both, and on where a ride must turn
the chair round instead (``turnarounds``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from maps.generate.paths import (
    TURN_DEG,
    arc_lengths,
    centreline,
    corner_radius,
    room_run,
    straight_length,
    unit,
)
from maps.generate.plan import Plan, Room
from maps.tools.mapgen import SPACING_M, V, offset_path
from protocol.geometry import FloatArray
from protocol.hospital_map import StationKind
from protocol.robot import DOCK_STRAIGHT_APPROACH_M

STATION_SPACING_M = 1.5  # [m] between stations where chairs wait
CHARGER_SPACING_M = 1.3  # [m] between chargers in a row
END_STATION_M = 0.25  # [m] a station "at a lane end" sits this far from it
CORNER_CLEARANCE_M = 0.8  # [m] straight tape on a station's other side, unless the lane ends
APPROACH_M = DOCK_STRAIGHT_APPROACH_M + 0.1  # [m] straight tape a station is placed with
EVENT_GAP_M = 1.5  # [m] between the corridor stretches where tapes leave or meet the bundle
DOOR_CLEARANCE_M = 0.6  # [m] a tape through a door keeps this far from its edges
ARC_INNER_M = 0.45  # [m] the innermost tape of a bundle's arc keeps at least this radius
FAR_X_M = 1000.0  # [m] a point far east on the corridor line (for offsetting)
MAX_TAPED_ROOMS = 9  # rooms beyond these stay untaped (store rooms)
DEPARTMENTS = ("radiology", "cardiology", "lab")

Role = Literal["ward", "department", "depot", "other"]


class LayoutFailed(Exception):
    """This draw of the random choices does not fit the plan; draw again."""


@dataclass(frozen=True, slots=True)
class RoomUse:
    room: Room
    role: Role
    area_kind: str  # the map's area kind: ward, radiology, ..., depot, other
    door_x: float


@dataclass
class Tape:
    """One tape, vertices in travel order (from the lobby, or from beside the bundle,
    into ``room``); ``span`` is the corridor stretch (x0, x1) where it leaves or meets
    the bundle."""

    room: str
    trunk: bool
    path: list[V]
    span: tuple[float, float]
    slot: int = -1  # a trunk tape's place in the bundle, 0 southernmost
    door_half_m: float = 1.0  # half the door width it needs: more for a slanting tape


@dataclass(frozen=True, slots=True)
class StationSpec:
    """A station ``s_m`` along its tape's path, facing along it (``forward``) or back."""

    name: str
    kind: StationKind
    tape: str
    s_m: float
    forward: bool
    area: str


@dataclass
class Layout:
    plan: Plan
    rooms: dict[str, RoomUse]
    bundle_size: int
    tapes: list[Tape] = field(default_factory=list)
    stations: list[StationSpec] = field(default_factory=list)

    def tape(self, room: str) -> Tape:
        return next(t for t in self.tapes if t.room == room)


def lay_tapes(plan: Plan, rng: np.random.Generator) -> Layout:
    """Rooms given roles, tapes laid and stations placed (``LayoutFailed`` if this
    draw does not fit)."""
    rooms = _assign_rooms(plan, rng)
    depts = [name for name, use in rooms.items() if use.role == "department"]
    n = min(int(rng.choice([1, 2, 3], p=[0.25, 0.4, 0.35])), len(depts) + 1)
    layout = Layout(plan, rooms, n)
    splits = [str(d) for d in rng.choice(depts, size=n - 1, replace=False)] if n > 1 else []
    lobby_ref = _lobby_reference(plan, n, rng)
    for exit_room, slot in _slots(layout, [*splits, "depot"]).items():
        layout.tapes.append(_trunk_tape(layout, exit_room, slot, lobby_ref, rng))
    for name, use in rooms.items():
        if use.role in ("ward", "department") and name not in splits:
            layout.tapes.append(_spur_tape(layout, name, rng))
    _check_spans(layout, lobby_ref)
    _place_stations(layout, rng)
    return layout


def _assign_rooms(plan: Plan, rng: np.random.Generator) -> dict[str, RoomUse]:
    """The depot at the far end of the corridor, departments, wards and store rooms."""
    rooms = sorted(plan.rooms, key=lambda r: (r.x0, -r.side))
    ends = [
        max((r for r in rooms if r.side == s), key=lambda r: r.x1) for s in {r.side for r in rooms}
    ]
    depot = ends[int(rng.integers(len(ends)))]
    depot_door = float(rng.uniform(depot.x0 + 1.8, depot.x1 - 1.8))
    eligible = [r for r in rooms if r is not depot and r.x1 < depot_door - 1.5]
    order = rng.permutation(len(eligible))
    taped = [eligible[i] for i in order[:MAX_TAPED_ROOMS]]
    n_dept = max(1, round(len(taped) * float(rng.uniform(0.35, 0.6))))
    n_store = 1 if len(taped) >= 4 and rng.random() < 0.4 else 0
    role: dict[int, Role] = {id(r): "other" for r in rooms}
    for i, r in enumerate(taped):
        role[id(r)] = "department" if i < n_dept else "ward"
    for r in taped[len(taped) - n_store :]:
        if role[id(r)] == "ward":
            role[id(r)] = "other"
    out = {"depot": RoomUse(depot, "depot", "depot", depot_door)}
    counts = {"ward": 0, "department": 0, "other": 0}
    for r in rooms:
        if r is depot:
            continue
        k, this = counts[role[id(r)]], role[id(r)]
        counts[this] += 1
        door = float(rng.uniform(r.x0 + 1.8, r.x1 - 1.8))
        if this == "ward":
            out[f"ward-{chr(ord('a') + k)}"] = RoomUse(r, "ward", "ward", door)
        elif this == "department":
            kind = DEPARTMENTS[k % len(DEPARTMENTS)]
            name = kind if k < len(DEPARTMENTS) else f"{kind}-{k // len(DEPARTMENTS) + 1}"
            out[name] = RoomUse(r, "department", kind, door)
        else:
            out[f"store-{k + 1}"] = RoomUse(r, "other", "other", door)
    return out


def _lobby_reference(plan: Plan, n: int, rng: np.random.Generator) -> list[V]:
    """The bundle's centre line in the lobby, its last vertex the lobby corner (a
    taped corner or arc of 45..135 deg onto the corridor line) or, 30 % of the time,
    the start of a straight run east."""
    x0, y0, x1, y1 = plan.lobby
    half = SPACING_M * (n - 1) / 2
    straight = [V(x0 + 1.0, plan.yc)]
    if rng.random() < 0.3:
        return straight
    sides = [+1, -1] if plan.two_sided else [+1]
    for _ in range(20):
        side = sides[int(rng.integers(len(sides)))]  # +1: from the north part, turning left
        turn = math.radians(float(rng.uniform(*TURN_DEG))) * side
        xk = float(rng.uniform(x0 + 3.5, x1 - 3.0))
        length = float(rng.uniform(4.0, 8.0))
        start = np.array([xk, plan.yc]) - length * unit(-turn)  # the turn brings it east
        if not (x0 + 1.0 + half <= start[0] <= x1 - 1.0 - half):
            continue
        if not (y0 + 1.0 + half <= start[1] <= y1 - 1.0 - half):
            continue
        r = corner_radius(rng, turn, length - 1.0)
        if r is not None:
            r = round(min(max(r, ARC_INNER_M + half), 3.0 - half), 2)
        return [V(round(float(start[0]), 4), round(float(start[1]), 4)), V(xk, plan.yc, r)]
    return straight


def _slots(layout: Layout, exit_rooms: list[str]) -> dict[str, int]:
    """Each exit's slot (0 south .. n-1 north), exits in corridor order, depot last: a
    tape leaving north must be the northernmost still in the bundle, so slots are
    taken from the outside in."""
    order = sorted(exit_rooms, key=lambda name: layout.rooms[name].door_x)
    if order[-1] != "depot":
        raise LayoutFailed("a department's door lies past the depot's")
    free = list(range(layout.bundle_size))
    return {name: free.pop() if layout.rooms[name].room.side > 0 else free.pop(0) for name in order}


def slot_offset(slot: int, n: int) -> float:
    """The tape's offset (m, + north) from the corridor line."""
    return round((slot - (n - 1) / 2) * SPACING_M, 4)


def _trunk_tape(
    layout: Layout, name: str, slot: int, lobby_ref: list[V], rng: np.random.Generator
) -> Tape:
    """The lobby part (offset from the reference), a corner of 45..135 deg (sharp or an
    arc) towards the room's door, then the room run."""
    use = layout.rooms[name]
    room = use.room
    theta = math.radians(float(rng.uniform(*TURN_DEG)))
    phi = room.side * theta
    y_t = layout.plan.yc + slot_offset(slot, layout.bundle_size)
    x_c = use.door_x - (room.wall_y - y_t) / math.tan(phi)
    door = np.array([use.door_x, room.wall_y])
    run = room_run(door, phi, room, _need_m(use.role), rng)
    if run is None:
        raise LayoutFailed(f"no tape fits into {name}")
    to_door = abs(room.wall_y - y_t) / abs(math.sin(phi))
    run_in = float(np.hypot(*(np.array([run.vertices[0].x, run.vertices[0].y]) - door)))
    r = corner_radius(rng, phi, to_door + run_in - run.tangent_m - 0.3)
    lobby = offset_path(
        [*lobby_ref, V(FAR_X_M, layout.plan.yc)], slot_offset(slot, layout.bundle_size)
    )
    tangent = 0.0 if r is None else r * math.tan(theta / 2.0)
    span = (min(x_c - tangent, use.door_x), max(x_c, use.door_x))
    path = [*lobby[:-1], V(round(x_c, 4), y_t, r), *run.vertices]
    # the tape keeps DOOR_CLEARANCE_M from the door's edges: d sin(phi) >= clearance
    half = max(1.0, DOOR_CLEARANCE_M / abs(math.sin(phi)))
    return Tape(name, True, path, span, slot, half)


def _spur_tape(layout: Layout, name: str, rng: np.random.Generator) -> Tape:
    """A tape from beside the bundle's outermost tape on the room's side, at right
    angles through the door into the room."""
    use = layout.rooms[name]
    room, x = use.room, use.door_x
    present = [t.slot for t in layout.tapes if t.trunk and t.span[0] - EVENT_GAP_M > x]
    if not present:
        raise LayoutFailed(f"no tape left in the corridor at {name}'s door")
    outer = max(present) if room.side > 0 else min(present)
    y_start = layout.plan.yc + slot_offset(outer, layout.bundle_size) + room.side * SPACING_M
    run = room_run(
        np.array([x, room.wall_y]), room.side * math.pi / 2, room, _need_m(use.role), rng
    )
    if run is None:
        raise LayoutFailed(f"no tape fits into {name}")
    return Tape(name, False, [V(x, round(y_start, 4)), *run.vertices], (x, x))


def _need_m(role: Role) -> float:
    """Straight tape after a room run's last corner, for the stations it will hold."""
    if role == "depot":
        return END_STATION_M + CHARGER_SPACING_M * 3 + APPROACH_M
    return END_STATION_M + APPROACH_M + STATION_SPACING_M


def _check_spans(layout: Layout, lobby_ref: list[V]) -> None:
    """Corners and meeting points along the corridor keep ``EVENT_GAP_M`` apart and clear
    of the lobby corner."""
    spans = sorted(t.span for t in layout.tapes)
    lobby_end = lobby_ref[-1].x + (0.0 if lobby_ref[-1].r is None else 3.0)
    if spans[0][0] - lobby_end < 2 * EVENT_GAP_M:
        raise LayoutFailed("a tape leaves the bundle too close to the lobby corner")
    for (_, hi), (lo, _) in itertools.pairwise(spans):
        if lo - hi < EVENT_GAP_M:
            raise LayoutFailed("two tapes leave or meet the bundle too close together")


def _place_stations(layout: Layout, rng: np.random.Generator) -> None:
    """Pickups in the lobby and the wards, destinations in the departments, chargers in
    a row and the depot at the depot tape's end."""
    taken: list[FloatArray] = []
    lobby_x1 = layout.plan.lobby_x1 - 0.5
    for i, tape in enumerate(t for t in layout.tapes if t.trunk):
        pts, s = _sampled(tape)
        lobby = [k for k in range(_index(s, END_STATION_M), len(pts), 10) if pts[k, 0] <= lobby_x1]
        if i > 0:
            lobby = lobby[int(rng.integers(5, 15)) :]  # stagger beside the first tape's
        for k in _pick(pts, s, lobby, +1, taken, int(rng.integers(1, 3))):
            _add(layout, "pickup", tape, float(s[k]), True, "lobby")
    for tape in layout.tapes:
        use = layout.rooms[tape.room]
        pts, s = _sampled(tape)
        end = _index(s, s[-1] - END_STATION_M)
        inside = [k for k in range(end, -1, -10) if use.room.contains(pts[k, 0], pts[k, 1], 0.3)]
        if use.role == "department":
            for k in _pick(pts, s, inside, -1, taken, int(rng.integers(1, 3))):
                _add(layout, "destination", tape, float(s[k]), True, tape.room)
        elif use.role == "ward":
            for k in _pick(pts, s, inside, -1, taken, int(rng.integers(1, 4))):
                _add(layout, "pickup", tape, float(s[k]), False, tape.room)
        elif use.role == "depot":
            _depot_row(layout, tape, pts, s, inside, rng)
    kinds = {st.kind for st in layout.stations}
    if not {"pickup", "destination", "charger", "depot"} <= kinds:
        raise LayoutFailed("a kind of station found no place")


def _depot_row(
    layout: Layout,
    tape: Tape,
    pts: FloatArray,
    s: FloatArray,
    inside: list[int],
    rng: np.random.Generator,
) -> None:
    """The depot at the tape's end, facing in; two to four chargers in a row behind it."""
    if not inside or straight_length(pts, s, inside[0], -1) < APPROACH_M:
        raise LayoutFailed("no straight end in the depot")
    _add(layout, "depot", tape, float(s[inside[0]]), True, "depot")
    room_m = straight_length(pts, s, inside[0], -1) - 0.2
    count = min(int(rng.integers(2, 5)), int(room_m / CHARGER_SPACING_M))
    for j in range(1, count + 1):
        _add(layout, "charger", tape, float(s[inside[0]]) - j * CHARGER_SPACING_M, True, "depot")


def _sampled(tape: Tape) -> tuple[FloatArray, FloatArray]:
    pts = centreline(tape.path)
    return pts, arc_lengths(pts)


def _index(s: FloatArray, s_m: float) -> int:
    return int(np.clip(np.searchsorted(s, s_m), 0, len(s) - 1))


def _pick(
    pts: FloatArray,
    s: FloatArray,
    candidates: list[int],
    straight_side: int,
    taken: list[FloatArray],
    want: int,
) -> list[int]:
    """Up to ``want`` candidate samples with ``APPROACH_M`` of straight tape towards
    ``straight_side`` and ``STATION_SPACING_M`` from every station so far."""
    out: list[int] = []
    for k in candidates:
        if len(out) == want:
            break
        if any(float(np.hypot(*(pts[k] - p))) < STATION_SPACING_M for p in taken):
            continue
        # both sides measured against the line the station faces along, so a station
        # on a corner's vertex (straight either way, but not on one line) is refused
        line = pts[min(k + 1, len(pts) - 1)] - pts[max(k - 1, 0)]
        if straight_length(pts, s, k, straight_side, line) < APPROACH_M:
            continue
        behind = straight_length(pts, s, k, -straight_side, line)
        to_end = float(s[k] if straight_side > 0 else s[-1] - s[k])
        if behind >= min(CORNER_CLEARANCE_M, to_end - 0.01):  # no corner right behind it
            out.append(k)
            taken.append(pts[k])
    return out


def _add(
    layout: Layout, kind: StationKind, tape: Tape, s_m: float, forward: bool, area: str
) -> None:
    count = sum(st.kind == kind for st in layout.stations) + 1
    if kind == "depot":
        name = "depot"
    elif kind == "charger":
        name = f"charger-{count}"
    elif area == "lobby":
        name = f"lobby-{sum(st.area == 'lobby' for st in layout.stations) + 1}"
    else:
        name = f"{area}-{sum(st.area == area for st in layout.stations) + 1}"
    layout.stations.append(StationSpec(name, kind, tape.room, round(s_m, 3), forward, area))
