"""The map rules that span more than one field, run by ``HospitalMap``'s validator.

Each check takes a whole map and returns one line per problem, ``field.path: reason``,
so that every problem in a file is reported at once; names must be unique, points lie
on the floor, stations sit on their lanes, tags exist in the dictionary and keep clear
of the tapes, and courses join stations of their own lane. The thresholds are the
format's public constants in ``protocol.map_parts``. A map is read through
``MapParts``, so the rules depend on the parts alone and ``HospitalMap`` on them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from protocol.geometry import project_onto_polyline
from protocol.map_parts import (
    FIDUCIAL_DICTIONARY_SIZE,
    FIDUCIAL_TAPE_CLEARANCE_M,
    STATION_LANE_TOLERANCE_M,
    STATION_YAW_TOLERANCE_RAD,
    TURNAROUND_LANE_TOLERANCE_M,
    Area,
    Course,
    Fiducial,
    FloorSpec,
    Lane,
    Station,
    Turnaround,
    Wall,
    angle_between,
    tape_clearance_m,
)


class MapParts(Protocol):
    """The fields of a map the rules read (``protocol.hospital_map.HospitalMap``)."""

    @property
    def floor(self) -> FloorSpec: ...
    @property
    def walls(self) -> Sequence[Wall]: ...
    @property
    def areas(self) -> Sequence[Area]: ...
    @property
    def lanes(self) -> Sequence[Lane]: ...
    @property
    def stations(self) -> Sequence[Station]: ...
    @property
    def fiducial_dictionary(self) -> str: ...
    @property
    def fiducials(self) -> Sequence[Fiducial]: ...
    @property
    def courses(self) -> Sequence[Course]: ...
    @property
    def turnarounds(self) -> Sequence[Turnaround]: ...


def map_problems(m: MapParts) -> list[str]:
    """Every cross-field problem of ``m``, in a fixed order (duplicates first)."""
    return [
        *_unique([lane.id for lane in m.lanes], "lanes", "id"),
        *_unique([a.name for a in m.areas], "areas", "name"),
        *_unique([s.name for s in m.stations], "stations", "name"),
        *_unique([f.id for f in m.fiducials], "fiducials", "id"),
        *_unique([c.name for c in m.courses], "courses", "name"),
        *_check_inside_floor(m),
        *_check_stations(m),
        *_check_fiducials(m),
        *_check_courses(m),
        *_check_turnarounds(m),
    ]


def _unique(values: list[Any], collection: str, field: str) -> list[str]:
    seen: set[Any] = set()
    out = []
    for i, v in enumerate(values):
        if v in seen:
            out.append(f"{collection}[{i}].{field}: duplicate value {v!r}")
        seen.add(v)
    return out


def _check_inside_floor(m: MapParts) -> list[str]:
    width, height = m.floor.size_m

    def outside(where: str, x: float, y: float) -> list[str]:
        if 0 <= x <= width and 0 <= y <= height:
            return []
        return [f"{where}: point ({x}, {y}) lies outside the floor 0..{width} x 0..{height} m"]

    out: list[str] = []
    for i, lane in enumerate(m.lanes):
        for j, v in enumerate(lane.path):
            out += outside(f"lanes[{i}].path[{j}]", v.x, v.y)
    for i, wall in enumerate(m.walls):
        for j, (x, y) in enumerate(wall.points):
            out += outside(f"walls[{i}].points[{j}]", x, y)
    for i, st in enumerate(m.stations):
        out += outside(f"stations[{i}].pose", st.pose.x, st.pose.y)
    for i, f in enumerate(m.fiducials):
        out += outside(f"fiducials[{i}]", f.x, f.y)
    return out


def _check_stations(m: MapParts) -> list[str]:
    """A station sits on its lane: on the centreline, docking yaw along the lane."""
    lanes = {lane.id: lane for lane in m.lanes}
    areas = {a.name for a in m.areas}
    out = []
    for i, st in enumerate(m.stations):
        if st.area is not None and st.area not in areas:
            out.append(f"stations[{i}].area: unknown area {st.area!r} (known: {_names(areas)})")
        if st.lane not in lanes:
            out.append(f"stations[{i}].lane: unknown lane {st.lane!r} (known: {_names(lanes)})")
            continue
        dist, _, heading = project_onto_polyline(
            lanes[st.lane].centreline, np.array([st.pose.x, st.pose.y])
        )
        if abs(dist) > STATION_LANE_TOLERANCE_M:
            out.append(
                f"stations[{i}].pose: station {st.name!r} is {abs(dist):.3f} m from lane "
                f"{st.lane!r}; it must be within {STATION_LANE_TOLERANCE_M} m"
            )
            continue
        off = min(
            angle_between(st.pose.yaw_rad, heading),
            math.pi - angle_between(st.pose.yaw_rad, heading),
        )
        if off > STATION_YAW_TOLERANCE_RAD:
            out.append(
                f"stations[{i}].pose.yaw_rad: {st.pose.yaw_rad} is {math.degrees(off):.1f} deg "
                f"off lane {st.lane!r} (heading {heading:.4f} rad or its reverse); "
                f"it must be within {math.degrees(STATION_YAW_TOLERANCE_RAD):.0f} deg"
            )
    return out


def _check_fiducials(m: MapParts) -> list[str]:
    """Tags exist in the declared dictionary and never cover a tape."""
    size = FIDUCIAL_DICTIONARY_SIZE[m.fiducial_dictionary]
    out = []
    for i, f in enumerate(m.fiducials):
        if f.id >= size:
            out.append(
                f"fiducials[{i}].id: {f.id} is not in {m.fiducial_dictionary} (ids 0..{size - 1})"
            )
        for lane in m.lanes:
            gap = tape_clearance_m(lane, f)
            if gap < FIDUCIAL_TAPE_CLEARANCE_M:
                tape = f"the tape of lane {lane.id!r}"
                how = (
                    f"overlaps {tape} by {-gap:.3f} m" if gap < 0 else f"is {gap:.3f} m from {tape}"
                )
                out.append(
                    f"fiducials[{i}]: tag {f.id} at ({f.x}, {f.y}) {how}; "
                    f"keep at least {FIDUCIAL_TAPE_CLEARANCE_M} m clear"
                )
    return out


def _check_courses(m: MapParts) -> list[str]:
    lanes = {lane.id for lane in m.lanes}
    stations = {s.name: s for s in m.stations}
    out = []
    for i, course in enumerate(m.courses):
        if course.lane not in lanes:
            out.append(f"courses[{i}].lane: unknown lane {course.lane!r} (known: {_names(lanes)})")
        for field in ("start", "end"):
            name = getattr(course, field)
            if name not in stations:
                out.append(f"courses[{i}].{field}: unknown station {name!r}")
            elif stations[name].lane != course.lane:
                out.append(
                    f"courses[{i}].{field}: station {name!r} sits on lane "
                    f"{stations[name].lane!r}, not on the course lane {course.lane!r}"
                )
    return out


def _check_turnarounds(m: MapParts) -> list[str]:
    """A turn-around is a disc of floor centred on a lane that no wall crosses."""
    width, height = m.floor.size_m
    out = []
    for i, t in enumerate(m.turnarounds):
        where, xy, r = f"turnarounds[{i}]", np.array([t.x, t.y]), t.radius_m
        if not (r <= t.x <= width - r and r <= t.y <= height - r):
            out.append(
                f"{where}: the disc of {r} m around ({t.x}, {t.y}) does not fit on the floor "
                f"0..{width} x 0..{height} m"
            )
        gaps = {lane.id: abs(project_onto_polyline(lane.centreline, xy)[0]) for lane in m.lanes}
        nearest = min(gaps, key=gaps.__getitem__)
        if gaps[nearest] > TURNAROUND_LANE_TOLERANCE_M:
            out.append(
                f"{where}: ({t.x}, {t.y}) is {gaps[nearest]:.3f} m from the nearest lane "
                f"{nearest!r}; a turn-around must be within {TURNAROUND_LANE_TOLERANCE_M} m of one"
            )
        for j, wall in enumerate(m.walls):
            gap = abs(project_onto_polyline(np.array(wall.points), xy)[0]) - wall.thickness_m / 2
            if gap < r:
                out.append(
                    f"{where}: wall {j} passes {gap:.2f} m from ({t.x}, {t.y}), inside the "
                    f"turn-around's {r} m"
                )
    return out


def _names(values: Any) -> str:
    return ", ".join(sorted(values)) or "none"
