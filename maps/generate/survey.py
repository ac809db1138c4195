"""What a map's floor has, measured on its geometry: the classes a generated floor varies.

Works on any map (the shipped demo hospital too), so a test can hold the generator
to what it claims by measuring its output, not by trusting its own record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maps.generate.palette import CLOSE_PAIRS
from maps.tools.mapgen import SPACING_M, junction_points
from protocol.geometry import (
    FloatArray,
    fillet_tangent_length,
    near_distances,
    project_onto_polyline,
    wrap_angle,
)
from protocol.hospital_map import HospitalMap, Lane

CORNER_MIN_DEG = 25.0  # [deg] a sharp vertex turning less is not a corner
BUNDLE_RUN_M = 1.0  # [m] tapes side by side over at least this long make a bundle
NEIGHBOUR_TOL_M = 0.015  # [m] a bundle neighbour lies k * SPACING_M away within this
END_M = 0.5  # [m] a station this close to its lane's end is "at the end"
MEET_M = 0.15  # [m] a lane end this close to another lane's inner part is a spur's end
TAG_REACH_M = 0.9  # [m] a junction with a tag this close is tagged
IN_VIEW_M = 1.0  # [m] two tapes this close are "beside" each other


@dataclass(frozen=True)
class Survey:
    arc_radii_m: tuple[float, ...]  # every rounded vertex
    corner_turns_deg: tuple[float, ...]  # every sharp corner, signed (+ left)
    max_bundle: int  # most tapes running side by side
    t_junctions: int  # corners where a neighbour tape goes straight on
    spurs: int  # lane ends that meet another lane's inner part
    stations_at_ends: int
    mid_along: int  # mid-lane stations facing along their lane's point order
    mid_against: int
    chargers_in_a_row: int  # most chargers on one lane
    tagged_junctions: int
    untagged_junctions: int
    close_pairs: tuple[tuple[str, str], ...]  # CLOSE_PAIRS whose tapes run beside each other
    floor_style: str
    turnarounds: int  # marked turn-around areas

    def classes(self) -> set[str]:
        """Names of the classes present, e.g. {"arc-tight", "corner-left", "bundle-3"}."""
        turns = [abs(t) for t in self.corner_turns_deg]
        found = {
            "arc": bool(self.arc_radii_m),
            "arc-tight": any(r <= 0.5 for r in self.arc_radii_m),
            "arc-wide": any(r >= 2.5 for r in self.arc_radii_m),
            "corner-left": any(t > 0 for t in self.corner_turns_deg),
            "corner-right": any(t < 0 for t in self.corner_turns_deg),
            "corner-45": any(t <= 55.0 for t in turns),
            "corner-90": any(80.0 <= t <= 100.0 for t in turns),
            "corner-135": any(t >= 125.0 for t in turns),
            f"bundle-{self.max_bundle}": True,
            "t-junction": self.t_junctions > 0,
            "spur": self.spurs > 0,
            "station-at-end": self.stations_at_ends > 0,
            "station-mid-along": self.mid_along > 0,
            "station-mid-against": self.mid_against > 0,
            "chargers-in-a-row": self.chargers_in_a_row >= 2,
            "tags-present": self.tagged_junctions > 0,
            "tags-missing": self.untagged_junctions > 0,
            f"floor-{self.floor_style}": True,
            "turn-around": self.turnarounds > 0,
        }
        found |= {f"close-{a}-{b}": True for a, b in self.close_pairs}
        return {name for name, present in found.items() if present}


def survey(hospital: HospitalMap) -> Survey:
    lanes = list(hospital.lanes)
    radii, turns = _vertices(lanes)
    at_end, along, against = _stations(hospital)
    chargers: dict[str, int] = {}
    for st in hospital.stations:
        if st.kind == "charger":
            chargers[st.lane] = chargers.get(st.lane, 0) + 1
    tagged = untagged = 0
    tags = np.array([[f.x, f.y] for f in hospital.fiducials]).reshape(-1, 2)
    for p, _ in junction_points(lanes):
        near = len(tags) and float(np.hypot(*(tags - p).T).min()) <= TAG_REACH_M
        tagged, untagged = (tagged + 1, untagged) if near else (tagged, untagged + 1)
    return Survey(
        arc_radii_m=tuple(radii),
        corner_turns_deg=tuple(turns),
        max_bundle=_max_bundle(lanes),
        t_junctions=_t_junctions(lanes),
        spurs=_spurs(lanes),
        stations_at_ends=at_end,
        mid_along=along,
        mid_against=against,
        chargers_in_a_row=max(chargers.values(), default=0),
        tagged_junctions=tagged,
        untagged_junctions=untagged,
        close_pairs=_close_pairs(lanes),
        floor_style=_floor_style(hospital),
        turnarounds=len(hospital.turnarounds),
    )


def _vertices(lanes: list[Lane]) -> tuple[list[float], list[float]]:
    radii, turns = [], []
    for lane in lanes:
        for i in range(1, len(lane.path) - 1):
            v = lane.path[i]
            if v.arc_radius_m is not None:
                radii.append(v.arc_radius_m)
            elif abs(t := _turn_deg(lane, i)) >= CORNER_MIN_DEG:
                turns.append(t)
    return radii, turns


def _turn_deg(lane: Lane, i: int) -> float:
    a, b, c = (np.array([lane.path[k].x, lane.path[k].y]) for k in (i - 1, i, i + 1))
    return math.degrees(wrap_angle(math.atan2(*(c - b)[::-1]) - math.atan2(*(b - a)[::-1])))


def _max_bundle(lanes: list[Lane]) -> int:
    """1 + the most other tapes lying 0.10 or 0.20 m beside one tape over ``BUNDLE_RUN_M``."""
    best = 1
    run = round(BUNDLE_RUN_M / 0.1)
    reach = 2 * SPACING_M + 0.05
    for lane in lanes:
        probes = lane.centreline[::10]
        count = np.zeros(len(probes), dtype=int)
        for other in lanes:
            if other.id == lane.id or not _boxes_meet(lane, other, reach):
                continue
            d = near_distances(probes, other.centreline[::2], reach)
            count += np.any([np.abs(d - k * SPACING_M) <= NEIGHBOUR_TOL_M for k in (1, 2)], axis=0)
        for size in range(int(count.max(initial=0)), 0, -1):
            if _longest_run(count >= size) >= run:
                best = max(best, size + 1)
                break
    return best


def _boxes_meet(a: Lane, b: Lane, margin_m: float) -> bool:
    lo_a, hi_a = a.centreline.min(axis=0), a.centreline.max(axis=0)
    lo_b, hi_b = b.centreline.min(axis=0), b.centreline.max(axis=0)
    return bool(np.all(lo_a - margin_m <= hi_b) and np.all(lo_b - margin_m <= hi_a))


def _longest_run(mask: np.ndarray) -> int:
    best = cur = 0
    for flag in mask:
        cur = cur + 1 if flag else 0
        best = max(best, cur)
    return best


def _t_junctions(lanes: list[Lane]) -> int:
    """Corners (sharp or rounded) where another tape runs 0.10 m beside, straight on,
    before and after the corner."""
    count = 0
    for lane in lanes:
        pts = np.array([[v.x, v.y] for v in lane.path])
        for i in range(1, len(pts) - 1):
            if abs(_turn_deg(lane, i)) < CORNER_MIN_DEG:
                continue
            r = lane.path[i].arc_radius_m
            t = 0.0 if r is None else fillet_tangent_length(pts[i - 1], pts[i], pts[i + 1], r)
            d = (pts[i] - pts[i - 1]) / np.linalg.norm(pts[i] - pts[i - 1])
            probes = np.array([pts[i] - (t + 0.5) * d, pts[i] + (t + 0.5) * d])
            for other in lanes:
                if other.id != lane.id:
                    gap = near_distances(probes, other.centreline, 0.2)
                    if np.all(np.abs(gap - SPACING_M) <= NEIGHBOUR_TOL_M):
                        count += 1
                        break
    return count


def _spurs(lanes: list[Lane]) -> int:
    count = 0
    for lane in lanes:
        for end in (lane.centreline[0], lane.centreline[-1]):
            for other in lanes:
                if other.id == lane.id:
                    continue
                line = other.centreline
                s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
                inner = line[(s > END_M) & (s < s[-1] - END_M)]
                if len(inner) and float(np.hypot(*(inner - end).T).min()) <= MEET_M:
                    count += 1
                    break
    return count


def _stations(hospital: HospitalMap) -> tuple[int, int, int]:
    at_end = along = against = 0
    for st in hospital.stations:
        lane = hospital.lane(st.lane)
        _, s0, heading = project_onto_polyline(lane.centreline, np.array([st.pose.x, st.pose.y]))
        if s0 < END_M or s0 > lane.length_m - END_M:
            at_end += 1
        elif math.cos(st.pose.yaw_rad - heading) > 0:
            along += 1
        else:
            against += 1
    return at_end, along, against


def _close_pairs(lanes: list[Lane]) -> tuple[tuple[str, str], ...]:
    found = []
    for a, b in CLOSE_PAIRS:
        pairs = [(x, y) for x in lanes for y in lanes if x.color == a and y.color == b]
        if any(_gap(x.centreline[::5], y.centreline) <= IN_VIEW_M for x, y in pairs):
            found.append((a, b))
    return tuple(found)


def _gap(points: FloatArray, other: FloatArray) -> float:
    return float(near_distances(points, other, IN_VIEW_M).min())


def _floor_style(hospital: HospitalMap) -> str:
    floor = hospital.floor
    if floor.flecks is not None:
        return "speckled"
    if floor.checker_rgb is not None:
        return "checkered"
    return "dark" if sum(floor.tile_rgb) / 3 < 128 else "light"
