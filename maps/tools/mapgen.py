"""Shared pieces of the map builders: offset tapes, stations on lanes, fiducials, YAML.

Everything a person would get wrong by hand is computed here: the vertices of
side-by-side tapes (``offset_path``), a station's docking yaw (the lane heading at
the station), and where a fiducial can lie beside the tapes without touching one.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from protocol.geometry import FloatArray, fillet_tangent_length, wrap_angle
from protocol.hospital_map import Lane, MapError, StationKind, heading_at, parse_map

SPACING_M = 0.10  # [m] centre-to-centre distance of side-by-side tapes
TAPE_WIDTH_M = 0.05  # [m]
FIDUCIAL_SIZE_M = 0.15  # [m] side of an ArUco DICT_4X4_50 tag
TAG_TAPE_DISTANCE_M = 0.27  # [m] a tag centre keeps this far from every tape centre
TAG_MAX_REACH_M = 0.80  # [m] farthest a tag may sit from its station or junction
TAG_WALL_DISTANCE_M = 0.35  # [m] tag centre to a wall centreline, at least
TAG_SPACING_M = 0.30  # [m] between tag centres
TAG_SEARCH_STEP_M = 0.01  # [m]
CORNER_MIN_TURN_RAD = math.radians(25.0)  # a vertex turning less is not a corner
MEET_DISTANCE_M = 0.15  # [m] a lane end this close to another lane's inner part meets it
END_ZONE_M = 0.5  # [m] lane ends this close to another lane's end start/stop as one bundle
STATION_TAG_AHEAD_M = 0.9  # [m] a station's tag lies this far ahead of its docking pose, in view
JUNCTION_MERGE_M = 0.6  # [m] corners of one bundle closer than this share one tag

# Saturated floor-tape colours whose hues lie far apart (red wraps around hue 0).
TAPE_RGB: dict[str, tuple[int, int, int]] = {
    "red": (200, 30, 40),
    "yellow": (235, 185, 20),
    "green": (20, 150, 70),
    "blue": (25, 90, 200),
    "purple": (130, 50, 160),
}


@dataclass(frozen=True, slots=True)
class V:
    """A lane vertex (m); ``r`` rounds the corner with a tangent arc of that radius."""

    x: float
    y: float
    r: float | None = None


def _q(value: float) -> float:
    """Round to 0.1 mm so the YAML stays short and -0.0 never appears."""
    return round(float(value), 4) + 0.0


def _yaw(angle_rad: float) -> float:
    """Wrap to [-pi, pi), then round to a micro-radian."""
    return round(wrap_angle(angle_rad), 6) + 0.0


def offset_path(path: Sequence[V], offset_m: float) -> list[V]:
    """The tape ``offset_m`` to the left of ``path`` (negative: to the right).

    Vertex i moves along the mitre m = (n_in + n_out) / (1 + n_in . n_out), with n the
    unit left normals of the adjacent segments, so every offset segment lies exactly
    |offset_m| from its original. An arc stays concentric: the left offset of a left
    turn is inside it, r' = r - offset_m; for a right turn r' = r + offset_m.
    """
    pts = np.array([[v.x, v.y] for v in path], dtype=np.float64)
    d = np.diff(pts, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normals = np.column_stack([-d[:, 1], d[:, 0]])
    out = []
    for i, v in enumerate(path):
        n_in, n_out = normals[max(i - 1, 0)], normals[min(i, len(normals) - 1)]
        p = pts[i] + offset_m * (n_in + n_out) / (1.0 + float(n_in @ n_out))
        radius = None
        if v.r is not None:
            left = float(np.sign(d[i - 1, 0] * d[i, 1] - d[i - 1, 1] * d[i, 0]))
            radius = _q(v.r - left * offset_m)
        out.append(V(_q(p[0]), _q(p[1]), radius))
    return out


def _vertex(v: V) -> Any:
    if v.r is None:
        return Flow([_q(v.x), _q(v.y)])
    return FlowMap(x=_q(v.x), y=_q(v.y), arc_radius_m=_q(v.r))


def _rect(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


class MapBuilder:
    """Collects a map's parts; ``build`` places the fiducials and validates the result."""

    def __init__(
        self,
        name: str,
        *,
        size_m: tuple[float, float],
        seed: int,
        fiducial_dictionary: str = "DICT_4X4_50",
    ) -> None:
        self.name = name
        self.fiducial_dictionary = fiducial_dictionary
        self.floor: dict[str, Any] = {"size_m": Flow([_q(size_m[0]), _q(size_m[1])]), "seed": seed}
        self.walls: list[dict[str, Any]] = []
        self.areas: list[dict[str, Any]] = []
        self.lanes: dict[str, Lane] = {}
        self.stations: list[dict[str, Any]] = []
        self.courses: list[dict[str, Any]] = []
        self.fiducials: list[dict[str, Any]] = []
        self.turnarounds: list[dict[str, Any]] = []
        self._tagged_stations = 0  # stations[:n] have their tags
        self._tagged_junctions: list[FloatArray] = []

    def lane(
        self,
        lane_id: str,
        color: str,
        path: Sequence[V],
        *,
        rgb: tuple[int, int, int] | None = None,
    ) -> None:
        """A tape along ``path``; ``rgb`` defaults to the colour's ``TAPE_RGB``."""
        raw = {
            "id": lane_id,
            "color": color,
            "rgb": Flow(TAPE_RGB[color] if rgb is None else rgb),
            "width_m": TAPE_WIDTH_M,
            "path": [_vertex(v) for v in path],
        }
        self.lanes[lane_id] = Lane.model_validate(raw)

    def station(
        self,
        name: str,
        kind: StationKind,
        lane_id: str,
        at: tuple[float, float],
        *,
        area: str | None = None,
        reverse: bool = False,
    ) -> None:
        """A station on ``lane_id`` at ``at``; docking yaw is the lane heading there
        (``reverse``: against the lane's point order)."""
        yaw = heading_at(self.lanes[lane_id], *at) + (math.pi if reverse else 0.0)
        pose = FlowMap(x=_q(at[0]), y=_q(at[1]), yaw_rad=_yaw(yaw))
        entry: dict[str, Any] = {"name": name, "kind": kind, "lane": lane_id, "pose": pose}
        if area is not None:
            entry["area"] = area
        self.stations.append(entry)

    def turn_round(self, name: str) -> None:
        """Face station ``name`` the other way along its lane, before its tag is laid
        (the tag goes ahead of the docking pose)."""
        index = next(i for i, st in enumerate(self.stations) if st["name"] == name)
        if index < self._tagged_stations:
            raise ValueError(f"station {name!r} has its tag already; turn it before lay_tags")
        entry = self.stations[index]
        pose = entry["pose"]
        entry["pose"] = FlowMap(x=pose["x"], y=pose["y"], yaw_rad=_yaw(pose["yaw_rad"] + math.pi))

    def turnaround(self, x: float, y: float, radius_m: float) -> None:
        """A marked turn-around area: a disc of ``radius_m`` centred on a lane at (x, y)."""
        self.turnarounds.append(FlowMap(x=_q(x), y=_q(y), radius_m=radius_m))

    def wall(self, *points: tuple[float, float], thickness_m: float = 0.15) -> None:
        pts = Flow([Flow([_q(x), _q(y)]) for x, y in points])
        self.walls.append({"points": pts, "thickness_m": thickness_m})

    def area(self, name: str, kind: str, x0: float, y0: float, x1: float, y1: float) -> None:
        polygon = Flow([Flow([_q(x), _q(y)]) for x, y in _rect(x0, y0, x1, y1)])
        self.areas.append({"name": name, "kind": kind, "polygon": polygon})

    def course(self, name: str, lane_id: str, start: str, end: str, description: str) -> None:
        self.courses.append(
            {"name": name, "lane": lane_id, "start": start, "end": end, "description": description}
        )

    def lay_tags(self, *, skip_junction: Callable[[FloatArray], bool] | None = None) -> None:
        """Tags for the stations and junctions added since the last call, numbered after
        the tags already laid and placed around them.

        A floor that gains stations keeps its tags: laying them again would renumber and
        move every one of them (new prints, new logs). ``build`` calls this once more.
        A junction ``skip_junction`` returns True for gets no tag, now or later.
        """
        stations = self.stations[self._tagged_stations :]
        junctions = [
            (p, heading)
            for p, heading in junction_points(list(self.lanes.values()))
            if all(float(np.hypot(*(p - q))) >= JUNCTION_MERGE_M for q in self._tagged_junctions)
        ]
        tagged = [(p, h) for p, h in junctions if skip_junction is None or not skip_junction(p)]
        self.fiducials += FiducialPlacer(self).place(stations, tagged)
        self._tagged_stations = len(self.stations)
        self._tagged_junctions += [p for p, _ in junctions]

    def build(self) -> dict[str, Any]:
        """The map as plain data, validated by ``protocol.hospital_map.parse_map``."""
        try:
            data = self.data()
            parse_map(data, f"<{self.name}>")
        except (MapError, NoFreeSpot) as exc:
            raise SystemExit(str(exc)) from None
        return data

    def data(self, *, tags: bool = True) -> dict[str, Any]:
        """The map as plain data, tags laid (``NoFreeSpot`` if one has no place), not
        validated. ``tags=False``: without laying the tags of new stations and
        junctions (a draft, to decide which way the stations face)."""
        if tags:
            self.lay_tags()
        data: dict[str, Any] = {
            "format_version": 1,
            "name": self.name,
            "floor": self.floor,
            "walls": self.walls,
            "areas": self.areas,
            "lanes": [self._lane_data(lane) for lane in self.lanes.values()],
            "stations": self.stations,
            "fiducial_dictionary": self.fiducial_dictionary,
            "fiducials": self.fiducials,
            "courses": self.courses,
        }
        if not data["courses"]:
            del data["courses"]
        if self.turnarounds:
            data["turnarounds"] = self.turnarounds
        return data

    @staticmethod
    def _lane_data(lane: Lane) -> dict[str, Any]:
        path = [_vertex(V(v.x, v.y, v.arc_radius_m)) for v in lane.path]
        rgb = Flow(list(lane.rgb))
        return {
            "id": lane.id,
            "color": lane.color,
            "rgb": rgb,
            "width_m": lane.width_m,
            "path": path,
        }


class NoFreeSpot(ValueError):
    """No place beside the tapes, clear of walls and other tags, for a fiducial."""


class FiducialPlacer:
    """Puts one tag beside each given station and each corner or meeting point of lanes.

    A station's anchor lies ``STATION_TAG_AHEAD_M`` ahead of its docking pose, so the
    camera sees the tag while approaching and once docked; a junction's anchor is the
    corner point on the tape. The tag goes at the smallest distance from its anchor
    (sideways for a station, in one of eight directions at a junction) where its centre is at
    least ``TAG_TAPE_DISTANCE_M`` from every tape centre, clear of walls, of other tags
    and inside the floor: right beside the outermost tape, where the front camera sees it.
    Tags the builder has already laid keep their places and ids.
    """

    def __init__(self, builder: MapBuilder) -> None:
        self.lanes = list(builder.lanes.values())
        self.samples = np.vstack([lane.centreline for lane in self.lanes])
        self.walls = [np.array(w["points"], dtype=np.float64) for w in builder.walls]
        self.size_m = tuple(builder.floor["size_m"])
        self.placed = [np.array([tag["x"], tag["y"]]) for tag in builder.fiducials]
        self.first_id = len(builder.fiducials)

    def place(
        self, stations: list[dict[str, Any]], junctions: list[tuple[FloatArray, float]]
    ) -> list[dict[str, Any]]:
        anchors: list[tuple[FloatArray, float, list[FloatArray]]] = []
        for st in stations:
            p, yaw = np.array([st["pose"]["x"], st["pose"]["y"]]), st["pose"]["yaw_rad"]
            ahead = np.array([math.cos(yaw), math.sin(yaw)])
            left = np.array([-ahead[1], ahead[0]])
            anchors.append((p + STATION_TAG_AHEAD_M * ahead, yaw, [left, -left]))
        diagonals = [np.array([math.cos(a), math.sin(a)]) for a in np.arange(8) * math.pi / 4]
        diagonals = diagonals[1::2] + diagonals[0::2]  # prefer the corner quadrants
        for p, heading in junctions:
            anchors.append((p, _yaw(heading), diagonals))
        tags: list[dict[str, Any]] = []
        for anchor, yaw, directions in anchors:
            spot = self._first_free(anchor, directions)
            if spot is None:
                raise NoFreeSpot(f"no free spot for a fiducial near ({anchor[0]}, {anchor[1]})")
            self.placed.append(spot)
            tags.append(
                FlowMap(
                    id=self.first_id + len(tags),
                    x=_q(spot[0]),
                    y=_q(spot[1]),
                    yaw_rad=yaw,
                    size_m=FIDUCIAL_SIZE_M,
                )
            )
        return tags

    def _first_free(self, anchor: FloatArray, directions: list[FloatArray]) -> FloatArray | None:
        near = self.samples[
            np.abs(self.samples - anchor).max(axis=1) < TAG_MAX_REACH_M + TAG_TAPE_DISTANCE_M
        ]
        for reach in np.arange(TAG_TAPE_DISTANCE_M, TAG_MAX_REACH_M, TAG_SEARCH_STEP_M):
            for direction in directions:
                spot = anchor + reach * direction
                if self._is_free(spot, near):
                    return spot
        return None

    def _is_free(self, spot: FloatArray, near: FloatArray) -> bool:
        margin = TAG_WALL_DISTANCE_M
        if not (margin <= spot[0] <= self.size_m[0] - margin):
            return False
        if not (margin <= spot[1] <= self.size_m[1] - margin):
            return False
        if len(near) and float(np.hypot(*(near - spot).T).min()) < TAG_TAPE_DISTANCE_M:
            return False
        if any(float(np.hypot(*(spot - q))) < TAG_SPACING_M for q in self.placed):
            return False
        return all(_polyline_distance(w, spot) >= TAG_WALL_DISTANCE_M for w in self.walls)


def junction_points(lanes: Sequence[Lane]) -> list[tuple[FloatArray, float]]:
    """Anchors (point on the tape, heading) of every corner and every lane end that
    meets another lane; anchors of one bundle's corners closer than JUNCTION_MERGE_M merge."""
    found: list[tuple[FloatArray, float]] = []
    for lane in lanes:
        for p, heading in _corners(lane) + _meeting_ends(lane, lanes):
            if all(float(np.hypot(*(p - q))) >= JUNCTION_MERGE_M for q, _ in found):
                found.append((p, heading))
    return found


def _corners(lane: Lane) -> list[tuple[FloatArray, float]]:
    """A sharp corner's anchor is its vertex, seen alike from both sides. A rounded one
    gets two, its tangent points, each seen by a robot about to enter the curve."""
    pts = np.array([[v.x, v.y] for v in lane.path])
    out = []
    for i in range(1, len(pts) - 1):
        d_in, d_out = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
        a_in, a_out = math.atan2(d_in[1], d_in[0]), math.atan2(d_out[1], d_out[0])
        if abs(wrap_angle(a_out - a_in)) < CORNER_MIN_TURN_RAD:
            continue
        radius = lane.path[i].arc_radius_m
        if radius is None:
            out.append((pts[i], a_in))
            continue
        t = fillet_tangent_length(pts[i - 1], pts[i], pts[i + 1], radius)
        out.append((pts[i] - t * d_in / np.linalg.norm(d_in), a_in))
        out.append((pts[i] + t * d_out / np.linalg.norm(d_out), a_out))
    return out


def _meeting_ends(lane: Lane, lanes: Sequence[Lane]) -> list[tuple[FloatArray, float]]:
    """Ends of ``lane`` that touch the inner part of another lane (a transfer point)."""
    line = lane.centreline
    ends = [(line[0], line[1] - line[0]), (line[-1], line[-1] - line[-2])]
    out = []
    for p, d in ends:
        for other in (o.centreline for o in lanes if o.id != lane.id):
            dist = np.hypot(*(other - p).T)
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(other, axis=0).T))])
            inner = (s > END_ZONE_M) & (s < s[-1] - END_ZONE_M)
            if inner.any() and float(dist[inner].min()) <= MEET_DISTANCE_M:
                out.append((p, math.atan2(d[1], d[0])))
                break
    return out


def _polyline_distance(points: FloatArray, p: FloatArray) -> float:
    a, b = points[:-1], points[1:]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-18), 0, 1)
    return float(np.hypot(*(a + t[:, None] * ab - p).T).min())


class Flow(list[Any]):
    """A sequence written on one line: ``[x, y]``."""


class FlowMap(dict[str, Any]):
    """A mapping written on one line: ``{x: 1.0, y: 2.0, yaw_rad: 0.0}``."""


class _Dumper(yaml.SafeDumper):
    def ignore_aliases(self, data: Any) -> bool:
        return True  # never anchors/aliases: every value is written out in full


_Dumper.add_representer(
    Flow, lambda dumper, seq: dumper.represent_sequence("tag:yaml.org,2002:seq", seq, True)
)
_Dumper.add_representer(
    FlowMap, lambda dumper, m: dumper.represent_mapping("tag:yaml.org,2002:map", m, True)
)


def to_yaml(data: dict[str, Any]) -> str:
    """Block style for the structure, one line per vertex, pose, tag and rgb."""
    text: str = yaml.dump(
        data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=100
    )
    return text


def write_or_check(path: Path, data: dict[str, Any], *, check: bool) -> bool:
    """Write ``path`` or, with ``check``, report whether it already holds ``data``."""
    text = to_yaml(data)
    if not check:
        path.write_text(text, encoding="utf-8")
        print(f"wrote {path.name}", file=sys.stderr)
        return True
    if path.exists() and path.read_text(encoding="utf-8") == text:
        return True
    print(f"{path.name} differs from its builder; run `python -m maps.tools`", file=sys.stderr)
    return False
