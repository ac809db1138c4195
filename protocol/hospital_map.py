"""The hospital map file format (docs/map-format.md), version 1.

A map is a YAML (or JSON) file: floor appearance, walls, areas, colored lanes,
stations and floor fiducials. ``load_map`` validates it and raises ``MapError``
with the file, the field path and the offending value; it never lets a pydantic
or YAML traceback reach the user.
"""

from __future__ import annotations

import json
import math
import re
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import ErrorDetails

from protocol.geometry import (
    FloatArray,
    Pose2D,
    fillet_polyline,
    fillet_tangent_length,
    polyline_length,
    project_onto_polyline,
)

MAP_FORMAT_VERSION = 1
STATION_LANE_TOLERANCE_M = 0.05  # [m] a station's docking pose must sit on its lane
STATION_YAW_TOLERANCE_RAD = math.radians(5.0)  # [rad] docking yaw vs lane direction (either way)
LANE_SAMPLE_STEP_M = 0.01  # [m] centreline sampling used by renderer, routing, metrics
FIDUCIAL_TAPE_CLEARANCE_M = 0.02  # [m] a tag's square must keep this far from every tape edge
FIDUCIAL_DICTIONARY_SIZE = {"DICT_4X4_50": 50, "DICT_4X4_100": 100, "DICT_5X5_100": 100}

RGB = Annotated[tuple[int, int, int], Field(description="8-bit sRGB colour")]
StationKind = Literal["pickup", "destination", "depot", "charger"]


class MapError(ValueError):
    """A map file that cannot be used, with a reason naming the file and field."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    def __eq__(self, other: object) -> bool:
        """Field by field: pydantic's fast ``__dict__`` check would compare cached arrays."""
        if type(other) is not type(self):
            return NotImplemented
        return all(getattr(self, f) == getattr(other, f) for f in type(self).model_fields)

    __hash__ = BaseModel.__hash__


def _check_rgb(value: tuple[int, int, int]) -> tuple[int, int, int]:
    if any(not 0 <= c <= 255 for c in value):
        raise ValueError("each channel must be an integer from 0 to 255")
    return value


class LightsSpec(_Model):
    """Ceiling lights on a grid: each leaves a glare spot on the glossy floor."""

    spacing_m: tuple[float, float] = (3.0, 3.0)
    offset_m: tuple[float, float] = (1.5, 1.5)


class FloorSpec(_Model):
    size_m: tuple[float, float] = Field(description="floor extent (x, y); origin at a corner")
    tile_size_m: float = Field(0.6, gt=0.05, le=2.0)
    tile_rgb: RGB = (206, 204, 197)
    tile_rgb_jitter: int = Field(6, ge=0, le=60, description="per-tile brightness spread")
    grout_rgb: RGB = (150, 147, 140)
    grout_width_m: float = Field(0.006, ge=0.0, le=0.05)
    stain_density_per_m2: float = Field(0.04, ge=0.0, le=5.0)
    seed: int = 0
    lights: LightsSpec = LightsSpec()

    @field_validator("size_m")
    @classmethod
    def _positive_size(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] <= 0 or v[1] <= 0 or v[0] > 500 or v[1] > 500:
            raise ValueError("both sides must be in (0, 500] metres")
        return v

    _rgb = field_validator("tile_rgb", "grout_rgb")(_check_rgb)


def _vertex(value: Any) -> Any:
    """Accept ``[x, y]`` as shorthand for ``{x: .., y: ..}``."""
    if isinstance(value, list | tuple) and len(value) == 2:
        return {"x": value[0], "y": value[1]}
    return value


class Vertex(_Model):
    x: float
    y: float
    arc_radius_m: float | None = Field(
        None, gt=0.0, description="round this corner with a tangent arc of this radius"
    )


LaneVertex = Annotated[Vertex, BeforeValidator(_vertex)]


class Wall(_Model):
    points: list[Annotated[tuple[float, float], Field()]] = Field(min_length=2)
    thickness_m: float = Field(0.15, gt=0.0, le=1.0)


class Area(_Model):
    """A named region (a department, a lobby) for labels and the dashboard."""

    name: str = Field(min_length=1)
    kind: Literal["lobby", "ward", "radiology", "cardiology", "lab", "depot", "corridor", "other"]
    polygon: list[tuple[float, float]] = Field(min_length=3)


class Lane(_Model):
    """One taped wayfinding line of one colour, a polyline with optional arcs."""

    id: str = Field(min_length=1, pattern=r"^[a-z0-9][a-z0-9_-]*$")
    color: str = Field(min_length=1, description="colour name the agent is told to follow")
    rgb: RGB
    width_m: float = Field(0.05, ge=0.01, le=0.3, description="tape width")
    path: list[LaneVertex] = Field(min_length=2)

    _rgb = field_validator("rgb")(_check_rgb)

    @model_validator(mode="after")
    def _arcs_fit(self) -> Lane:
        pts = np.array([[v.x, v.y] for v in self.path])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg < 1e-6):
            i = int(np.argmax(seg < 1e-6))
            raise ValueError(f"path[{i}]..path[{i + 1}]: two consecutive path vertices coincide")
        used = np.zeros(len(seg))
        for i, v in enumerate(self.path):
            if v.arc_radius_m is None:
                continue
            if i in (0, len(self.path) - 1):
                raise ValueError(f"path[{i}].arc_radius_m: an end vertex cannot be rounded")
            t = fillet_tangent_length(pts[i - 1], pts[i], pts[i + 1], v.arc_radius_m)
            used[i - 1] += t
            used[i] += t
        over = np.nonzero(used > seg + 1e-9)[0]
        if len(over):
            i = int(over[0])
            radii = [f"path[{j}].arc_radius_m={self.path[j].arc_radius_m}" for j in (i, i + 1)]
            raise ValueError(
                f"path[{i}]..path[{i + 1}]: the tangent arcs need {used[i]:.3f} m but the "
                f"segment is {seg[i]:.3f} m long ({', '.join(r for r in radii if 'None' not in r)})"
                "; use a smaller arc_radius_m"
            )
        return self

    @cached_property
    def centreline(self) -> FloatArray:
        """The lane centre sampled every ``LANE_SAMPLE_STEP_M`` (N x 2, metres)."""
        pts = np.array([[v.x, v.y] for v in self.path])
        return fillet_polyline(pts, [v.arc_radius_m for v in self.path], LANE_SAMPLE_STEP_M)

    @cached_property
    def length_m(self) -> float:
        return polyline_length(self.centreline)


class StationPose(_Model):
    x: float
    y: float
    yaw_rad: float = Field(description="robot heading when docked (the towing direction)")

    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw_rad)


class Station(_Model):
    name: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9][A-Za-z0-9 _.-]*$")
    kind: StationKind
    lane: str = Field(description="id of the lane the station sits on")
    pose: StationPose = Field(description="the robot's pose when docked here")
    area: str | None = None


class Fiducial(_Model):
    """An ArUco tag on the floor, square, centre at (x, y), yaw of its +x edge."""

    id: int = Field(ge=0, le=999)
    x: float
    y: float
    yaw_rad: float = 0.0
    size_m: float = Field(0.15, gt=0.02, le=1.0)


class Course(_Model):
    """A named test course: follow ``lane`` from station ``start`` to station ``end``."""

    name: str = Field(min_length=1, pattern=r"^[a-z0-9][a-z0-9_-]*$")
    lane: str
    start: str
    end: str
    description: str = ""


class HospitalMap(_Model):
    format_version: Literal[1]
    name: str = Field(min_length=1)
    floor: FloorSpec
    walls: list[Wall] = []
    areas: list[Area] = []
    lanes: list[Lane] = Field(min_length=1)
    stations: list[Station] = []
    fiducial_dictionary: Literal["DICT_4X4_50", "DICT_4X4_100", "DICT_5X5_100"] = "DICT_4X4_50"
    fiducials: list[Fiducial] = []
    courses: list[Course] = []

    @model_validator(mode="after")
    def _cross_references(self) -> HospitalMap:
        """Every rule that needs more than one field; all problems are reported at once."""
        problems = [
            *_unique([lane.id for lane in self.lanes], "lanes", "id"),
            *_unique([a.name for a in self.areas], "areas", "name"),
            *_unique([s.name for s in self.stations], "stations", "name"),
            *_unique([f.id for f in self.fiducials], "fiducials", "id"),
            *_unique([c.name for c in self.courses], "courses", "name"),
            *_check_inside_floor(self),
            *_check_stations(self),
            *_check_fiducials(self),
            *_check_courses(self),
        ]
        if problems:
            raise ValueError("\n".join(problems))
        return self

    def lane(self, lane_id: str) -> Lane:
        for lane in self.lanes:
            if lane.id == lane_id:
                return lane
        raise KeyError(lane_id)

    def station(self, name: str) -> Station:
        for st in self.stations:
            if st.name == name:
                return st
        raise KeyError(name)

    def course(self, name: str) -> Course:
        for c in self.courses:
            if c.name == name:
                return c
        raise KeyError(name)

    def lanes_of_color(self, color: str) -> list[Lane]:
        return [lane for lane in self.lanes if lane.color == color]


def _unique(values: list[Any], collection: str, field: str) -> list[str]:
    seen: set[Any] = set()
    out = []
    for i, v in enumerate(values):
        if v in seen:
            out.append(f"{collection}[{i}].{field}: duplicate value {v!r}")
        seen.add(v)
    return out


def _check_inside_floor(m: HospitalMap) -> list[str]:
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


def _check_stations(m: HospitalMap) -> list[str]:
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


def _check_fiducials(m: HospitalMap) -> list[str]:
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


def _check_courses(m: HospitalMap) -> list[str]:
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


def _names(values: Any) -> str:
    return ", ".join(sorted(values)) or "none"


def tape_clearance_m(lane: Lane, fiducial: Fiducial) -> float:
    """Gap (m) between a fiducial's square and the lane's tape; negative if they overlap.

    The centreline samples are moved into the tag frame, where the square is
    |u|, |v| <= size/2; the point-to-square distance minus half the tape width is the gap.
    """
    half = fiducial.size_m / 2.0
    c, s = math.cos(fiducial.yaw_rad), math.sin(fiducial.yaw_rad)
    rel = lane.centreline - np.array([fiducial.x, fiducial.y])
    u = np.abs(rel[:, 0] * c + rel[:, 1] * s) - half
    v = np.abs(-rel[:, 0] * s + rel[:, 1] * c) - half
    outside = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    inside = np.minimum(np.maximum(u, v), 0.0)  # negative depth for samples within the square
    return float((outside + inside).min() - lane.width_m / 2.0)


def _format_location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("function-after", "function-before") or "[" in str(part):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


_PATH_PREFIX = re.compile(r"^[A-Za-z_][\w.\[\]]*(\.\.[\w.\[\]]+)?: ")
_MAX_PROBLEM_LINES = 12


def _describe(err: ErrorDetails) -> list[str]:
    """One line per problem: ``field.path: reason (got value)``."""
    loc = tuple(err["loc"])
    where = _format_location(loc)
    msg = str(err["msg"]).removeprefix("Value error, ")
    if err["type"] == "missing" and loc and isinstance(loc[-1], int):
        return [f"{_format_location(loc[:-1])}: too few items (got {_shown(err['input'])})"]
    if err["type"] == "missing":
        return [f"{where}: required field is missing"]
    if err["type"] == "model_type" and err.get("ctx", {}).get("class_name") == "Vertex":
        msg = "a vertex is [x, y] or {x: .., y: .., arc_radius_m: ..}"
    if err["type"] == "extra_forbidden":
        allowed = _allowed_fields(tuple(err["loc"]))
        return [f"{where}: unknown field" + (f" (allowed: {allowed})" if allowed else "")]
    value = err.get("input")
    if isinstance(value, dict):  # a model-level rule: its message names the fields itself
        return [_join(where, line) for line in msg.splitlines()]
    return [f"{where}: {msg} (got {_shown(value)})"]


def _shown(value: Any) -> str:
    shown = json.dumps(value, default=str)
    return shown if len(shown) <= 80 else shown[:77] + "..."


def _join(where: str, line: str) -> str:
    if where == "(top level)":
        return line
    return f"{where}.{line}" if _PATH_PREFIX.match(line) else f"{where}: {line}"


def _allowed_fields(loc: tuple[int | str, ...]) -> str:
    """The field names of the model that holds ``loc``'s last part, for typo hints."""
    model: type[BaseModel] | None = HospitalMap
    for part in loc[:-1]:
        if isinstance(part, int) or model is None:
            continue
        field = model.model_fields.get(str(part))
        model = _model_in(field.annotation) if field else None
    return ", ".join(model.model_fields) if model else ""


def _model_in(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        if (found := _model_in(arg)) is not None:
            return found
    return None


def parse_map(data: Any, source: str = "<map>") -> HospitalMap:
    """Validate already-parsed map data; errors name ``source`` and the field."""
    if not isinstance(data, dict):
        raise MapError(f"{source}: the top level must be a mapping, got {type(data).__name__}")
    try:
        return HospitalMap.model_validate(data)
    except ValidationError as exc:
        lines = [line for e in exc.errors() for line in _describe(e)]
        shown = lines[:_MAX_PROBLEM_LINES]
        more = len(lines) - len(shown)
        tail = f"\n  ... and {more} more" if more > 0 else ""
        raise MapError(f"{source}: invalid map\n  " + "\n  ".join(shown) + tail) from None


def load_map(path: str | Path) -> HospitalMap:
    """Read and validate a map file (.yaml, .yml or .json)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MapError(f"{p}: no such map file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{p}: cannot read map file: {getattr(exc, 'strerror', exc)}") from None
    try:
        data = json.loads(text) if p.suffix == ".json" else yaml.safe_load(text)
    except json.JSONDecodeError as exc:
        raise MapError(
            f"{p}: not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    except yaml.YAMLError as exc:
        raise MapError(f"{p}: not valid YAML{_yaml_where(exc)}") from None
    return parse_map(data, str(p))


def _yaml_where(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{at}: {problem}"


def heading_at(lane: Lane, x: float, y: float) -> float:
    """Lane direction (rad) at the point of the lane closest to (x, y)."""
    return project_onto_polyline(lane.centreline, np.array([x, y]))[2]


def angle_between(a_rad: float, b_rad: float) -> float:
    return abs(math.atan2(math.sin(a_rad - b_rad), math.cos(a_rad - b_rad)))
