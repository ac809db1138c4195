"""``generate_map``: a whole generated floor as map data, deterministic per seed.

Draws a plan and its tapes (``plan``, ``tapes``) until they fit, checks that no two
tapes touch and every tape clears the walls, turns the canonical frame into the
map's (``frame``), colours the tapes (``palette``) and dresses the floor
(``floors``). Then the towing search, handed in as ``orient``, says which stations
to turn round and which candidate turn-around sites (``turnarounds``) to mark so
that every ride has a towing route. Last come the fiducial tags: one beside every
station, and at some of the corners and meeting points only, as on real floors
where tags go missing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from maps.generate.floors import FLOOR_STYLES, FloorStyle, floor_appearance
from maps.generate.frame import Frame
from maps.generate.palette import TAPE_COLOURS, colour_tapes
from maps.generate.paths import arc_lengths, centreline, polyline_distance, unit
from maps.generate.plan import OUTER_M, plan_floor
from maps.generate.tapes import Layout, LayoutFailed, StationSpec, Tape, lay_tapes
from maps.generate.turnarounds import TURNAROUND_RADIUS_M, turnaround_sites
from maps.tools.mapgen import Flow, MapBuilder, NoFreeSpot, V, junction_points
from protocol.errors import TowFleetError
from protocol.geometry import FloatArray, near_distances
from protocol.hospital_map import (
    FIDUCIAL_DICTIONARY_SIZE,
    HospitalMap,
    MapError,
    Turnaround,
    heading_at,
    parse_map,
)

DEFAULT_SIZE_M = (40.0, 28.0)  # [m] x, y of a generated floor unless asked otherwise
SIZE_LIMITS_M = ((26.0, 120.0), (14.0, 120.0))  # [m] longer side, shorter side
MAX_DRAWS = 60  # plans drawn per attempt before giving up
WALL_CLEARANCE_M = 0.45  # [m] tape centre to wall centreline (a 0.46 m robot clears it)
TAPE_GAP_M = 0.095  # [m] tape centres at least this far apart: tapes never touch or cross
IN_VIEW_M = 1.2  # [m] tapes this close get colours the agent tells apart (map check: 1.0)
UNTAGGED_SHARE = 0.35  # share of junctions whose tag is missing
ENTRANCE_M = 3.0  # [m] the gap in the lobby's outer wall


class GenerationFailed(TowFleetError):
    """No floor could be drawn for this seed and size; the message says which."""


class Orientation(Protocol):
    """The towing search's advice on a draft floor (``routing.orientation.Orientation``)."""

    @property
    def turned(self) -> Sequence[str]:
        """Pickups and destinations to face the other way along their lane."""
        ...

    @property
    def turnarounds(self) -> Sequence[int]:
        """Indices of the candidate sites to mark."""
        ...

    @property
    def unserved(self) -> Sequence[tuple[str, str]]:
        """(pickup, destination) rides without a towing route even so."""
        ...


# The draft floor (tapes and stations, no tags) and the candidate turn-around sites to
# the advice: ``routing.orientation.orient_for_towing``. This package may not import
# the routing layer, so the caller hands it in.
Orient = Callable[[HospitalMap, Sequence[Turnaround]], Orientation]


def check_size(size_m: tuple[float, float]) -> tuple[float, float]:
    """``size_m`` if a generated floor fits it, else ``GenerationFailed`` naming the limits."""
    (lo_l, hi_l), (lo_s, hi_s) = SIZE_LIMITS_M
    longer, shorter = max(size_m), min(size_m)
    if not (lo_l <= longer <= hi_l and lo_s <= shorter <= hi_s):
        raise GenerationFailed(
            f"a generated floor is {lo_l:g}..{hi_l:g} m on its longer side and "
            f"{lo_s:g}..{hi_s:g} m on its shorter one, got {size_m[0]:g} x {size_m[1]:g}"
        )
    return size_m


def generate_map(
    seed: int,
    *,
    orient: Orient,
    size_m: tuple[float, float] = DEFAULT_SIZE_M,
    attempt: int = 0,
) -> dict[str, Any]:
    """The map data of floor ``seed`` (a ``parse_map``-valid mapping). ``orient`` is the
    towing search's advice on which way stations face and where to mark turn-arounds
    (``Orient``). ``attempt`` draws an independent floor for the same seed (``towfleet
    map generate`` would move on to the next one if the map check found an error)."""
    check_size(size_m)
    rng = np.random.default_rng([seed % 2**63, attempt, 13])
    frame = Frame.drawn(size_m, rng)
    style: FloorStyle = FLOOR_STYLES[int(rng.integers(len(FLOOR_STYLES)))]  # type: ignore[assignment]
    for _ in range(MAX_DRAWS):
        plan = plan_floor(frame.canonical_m, rng)
        try:
            layout = lay_tapes(plan, rng)
            walls = _walls(layout, rng)
            _check_clearances(layout, walls)
            b = _draft(layout, walls, frame, style, seed, rng)
            _face_the_rides(b, _sites(layout, walls, frame), orient)
            data = _tagged(b, rng)
            parse_map(data, f"<generated {seed}>")
        except (LayoutFailed, NoFreeSpot, MapError, ValueError):
            # ValueError: a lane whose arcs overrun its segments (pydantic), or no tape
            # colour left beside the tapes in view: both are draws that did not fit
            continue
        return data
    raise GenerationFailed(f"no floor fits seed {seed} at {size_m[0]:g} x {size_m[1]:g} m")


Wall = list[tuple[float, float]]


def _walls(layout: Layout, rng: np.random.Generator) -> list[Wall]:
    """Outer walls (an entrance in the lobby's), corridor walls with a door into every
    room, the lobby's east wall and the partitions between rooms (canonical frame)."""
    plan = layout.plan
    lx, ly = plan.size_m[0] - OUTER_M, plan.size_m[1] - OUTER_M
    o = OUTER_M
    y_e = float(rng.uniform(o + 1.0 + ENTRANCE_M / 2, ly - 1.0 - ENTRANCE_M / 2))
    walls: list[Wall] = [
        [(o, y_e - ENTRANCE_M / 2), (o, o), (lx, o), (lx, ly), (o, ly), (o, y_e + ENTRANCE_M / 2)]
    ]
    halves = {t.room: t.door_half_m for t in layout.tapes}
    for side in (+1, -1):
        rooms = {n: u for n, u in layout.rooms.items() if u.room.side == side}
        if not rooms:
            continue
        y = plan.yc + side * plan.hw
        edges = [plan.lobby_x1]
        for name, use in sorted(rooms.items(), key=lambda kv: kv[1].door_x):
            half = halves.get(name, 1.0)
            edges += [use.door_x - half, use.door_x + half]
        edges.append(lx)
        walls += [[(a, y), (b, y)] for a, b in zip(edges[::2], edges[1::2], strict=True)]
        far = ly if side > 0 else o
        walls.append([(plan.lobby_x1, y), (plan.lobby_x1, far)])
        for use in rooms.values():
            if use.room.x1 < lx - 1e-6:
                walls.append([(use.room.x1, y), (use.room.x1, far)])
    return walls


def _check_clearances(layout: Layout, walls: list[Wall]) -> None:
    """No two tapes touch or cross; every tape keeps ``WALL_CLEARANCE_M`` from the walls."""
    lines = {t.room: centreline(t.path) for t in layout.tapes}
    for key, pts in lines.items():
        probes = pts[::5]
        for wall in walls:
            if polyline_distance(np.array(wall), probes) < WALL_CLEARANCE_M:
                raise LayoutFailed(f"the tape to {key} passes too close to a wall")
        for other, pts_b in lines.items():
            if other <= key:
                continue
            d = near_distances(pts_b[::2], pts, 0.3)
            if float(d.min()) < TAPE_GAP_M:
                raise LayoutFailed(f"the tapes to {key} and {other} touch")


def _draft(
    layout: Layout,
    walls: list[Wall],
    frame: Frame,
    style: FloorStyle,
    seed: int,
    rng: np.random.Generator,
) -> MapBuilder:
    """The floor in the map's frame: walls, areas, coloured tapes and stations, no tags."""
    b = MapBuilder(f"generated hospital {seed}", size_m=frame.size_m, seed=seed)
    b.floor.update(_flow_colours(floor_appearance(style, rng)))
    for wall in walls:
        b.wall(*(frame.point(x, y) for x, y in wall))
    _areas(b, layout, frame)
    colours = colour_tapes(_colour_order(layout), _in_view(layout), rng)
    ids = {}
    for tape in layout.tapes:
        path = [V(*frame.point(v.x, v.y), v.r) for v in tape.path]
        if rng.random() < 0.5:
            path.reverse()  # lanes are driven both ways; their point order is arbitrary
        ids[tape.room] = f"{colours[tape.room]}-{tape.room}"
        b.lane(ids[tape.room], colours[tape.room], path, rgb=TAPE_COLOURS[colours[tape.room]])
    for st in layout.stations:
        _station(b, st, layout.tape(st.tape), ids[st.tape], frame)
    return b


def _sites(layout: Layout, walls: list[Wall], frame: Frame) -> list[Turnaround]:
    """The candidate turn-around sites in the map's frame, at the 0.1 mm the map keeps."""
    return [
        Turnaround(x=round(x, 4), y=round(y, 4), radius_m=TURNAROUND_RADIUS_M)
        for x, y in (frame.point(*p) for p in turnaround_sites(layout, walls))
    ]


def _face_the_rides(b: MapBuilder, sites: list[Turnaround], orient: Orient) -> None:
    """Turn round the stations and mark the sites ``orient`` advises on the draft. A
    ride it leaves without a route makes this a draw that does not fit (the sites are
    laid so that none is left: tests/maps/generate holds seeds to it)."""
    advice = orient(parse_map(b.data(tags=False), f"<draft of {b.name}>"), sites)
    if advice.unserved:
        a, goal = advice.unserved[0]
        raise LayoutFailed(f"no towing route from {a} to {goal}, even with a turn-around")
    for name in advice.turned:
        b.turn_round(name)
    for i in advice.turnarounds:
        b.turnaround(sites[i].x, sites[i].y, sites[i].radius_m)


def _tagged(b: MapBuilder, rng: np.random.Generator) -> dict[str, Any]:
    """The map data with its tags laid, in the smallest dictionary that holds them."""
    untagged = _untagged_junctions(b, rng)
    b.lay_tags(skip_junction=lambda p: any(float(np.hypot(*(p - q))) < 1e-6 for q in untagged))
    data = b.data()
    count = len(data["fiducials"])
    fits = [
        d for d, n in sorted(FIDUCIAL_DICTIONARY_SIZE.items(), key=lambda kv: kv[1]) if count <= n
    ]
    if not fits:
        raise LayoutFailed(f"{count} tags are more than any dictionary holds")
    data["fiducial_dictionary"] = fits[0]
    return data


def _flow_colours(floor: dict[str, Any]) -> dict[str, Any]:
    """The floor fields with every colour written on one line, as the shipped maps do."""
    out = {k: Flow(v) if k.endswith("_rgb") else v for k, v in floor.items()}
    flecks = floor.get("flecks")
    if flecks is not None:
        out["flecks"] = {**flecks, "rgb": Flow([Flow(c) for c in flecks["rgb"]])}
    return out


def _areas(b: MapBuilder, layout: Layout, frame: Frame) -> None:
    plan = layout.plan
    b.area("lobby", "lobby", *frame.rect(*plan.lobby))
    b.area(
        "corridor",
        "corridor",
        *frame.rect(plan.lobby_x1, plan.yc - plan.hw, plan.corridor_x1, plan.yc + plan.hw),
    )
    for name, use in layout.rooms.items():
        r = use.room
        b.area(name, use.area_kind, *frame.rect(r.x0, r.y0, r.x1, r.y1))


def _colour_order(layout: Layout) -> list[str]:
    """Trunk tapes from the middle of the bundle out, then the spurs."""
    n = layout.bundle_size
    trunk = sorted((t for t in layout.tapes if t.trunk), key=lambda t: abs(t.slot - (n - 1) / 2))
    return [t.room for t in trunk] + [t.room for t in layout.tapes if not t.trunk]


def _in_view(layout: Layout) -> dict[str, set[str]]:
    """For each tape, the tapes that come within ``IN_VIEW_M`` of it."""
    lines = {t.room: centreline(t.path)[::5] for t in layout.tapes}
    out: dict[str, set[str]] = {k: set() for k in lines}
    for a, pa in lines.items():
        for c, pc in lines.items():
            if a < c and float(near_distances(pa, pc, IN_VIEW_M).min()) <= IN_VIEW_M:
                out[a].add(c)
                out[c].add(a)
    return out


def _station(b: MapBuilder, st: StationSpec, tape: Tape, lane_id: str, frame: Frame) -> None:
    """The station at ``st.s_m`` along the canonical tape, facing as it says, in the
    map's frame; ``reverse`` is then relative to the lane's (possibly reversed) order."""
    pts = centreline(tape.path)
    s = arc_lengths(pts)
    p = np.array([np.interp(st.s_m, s, pts[:, 0]), np.interp(st.s_m, s, pts[:, 1])])
    k = int(np.clip(np.searchsorted(s, st.s_m), 1, len(s) - 1))
    d = pts[k] - pts[k - 1]
    heading = math.atan2(d[1], d[0]) + (0.0 if st.forward else math.pi)
    ahead = p + 0.1 * unit(heading)
    at, to = frame.point(*p), frame.point(*ahead)
    facing = math.atan2(to[1] - at[1], to[0] - at[0])
    lane_heading = heading_at(b.lanes[lane_id], *at)
    reverse = math.cos(facing - lane_heading) < 0
    b.station(st.name, st.kind, lane_id, at, area=st.area, reverse=reverse)


def _untagged_junctions(b: MapBuilder, rng: np.random.Generator) -> list[FloatArray]:
    """The junctions left without a tag: about ``UNTAGGED_SHARE``, at least one when
    there are two or more, and never all of them."""
    points = [p for p, _ in junction_points(list(b.lanes.values()))]
    if len(points) < 2:
        return []
    skip = rng.random(len(points)) < UNTAGGED_SHARE
    if not skip.any():
        skip[int(rng.integers(len(points)))] = True
    if skip.all():
        skip[int(rng.integers(len(points)))] = False
    return [p for p, s in zip(points, skip, strict=True) if s]
