"""The hospital map file format (docs/map-format.md), version 1.

A map is a YAML (or JSON) file: floor appearance, walls, areas, colored lanes,
stations and floor fiducials. ``load_map`` validates it and raises ``MapError``
with the file, the field path and the offending value; it never lets a pydantic
or YAML traceback reach the user. The parts are ``protocol.map_parts`` (re-exported
here), the rules that span several fields ``protocol.map_checks``, the wording of
pydantic and YAML errors ``protocol.map_errors``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import Field, ValidationError, model_validator

from protocol.errors import TowFleetError
from protocol.map_checks import map_problems
from protocol.map_errors import validation_problems, yaml_where
from protocol.map_parts import (
    FIDUCIAL_DICTIONARY_SIZE,
    FIDUCIAL_TAPE_CLEARANCE_M,
    LANE_SAMPLE_STEP_M,
    MAP_FORMAT_VERSION,
    STATION_LANE_TOLERANCE_M,
    STATION_YAW_TOLERANCE_RAD,
    TURNAROUND_LANE_TOLERANCE_M,
    TURNAROUND_MIN_RADIUS_M,
    Area,
    Course,
    Fiducial,
    FlecksSpec,
    FloorSpec,
    Lane,
    LaneVertex,
    LightsSpec,
    Station,
    StationKind,
    StationPose,
    Turnaround,
    Vertex,
    Wall,
    _Model,
    angle_between,
    heading_at,
    tape_clearance_m,
)

__all__ = [
    "FIDUCIAL_DICTIONARY_SIZE",
    "FIDUCIAL_TAPE_CLEARANCE_M",
    "LANE_SAMPLE_STEP_M",
    "MAP_FORMAT_VERSION",
    "STATION_LANE_TOLERANCE_M",
    "STATION_YAW_TOLERANCE_RAD",
    "TURNAROUND_LANE_TOLERANCE_M",
    "TURNAROUND_MIN_RADIUS_M",
    "Area",
    "Course",
    "Fiducial",
    "FlecksSpec",
    "FloorSpec",
    "HospitalMap",
    "Lane",
    "LaneVertex",
    "LightsSpec",
    "MapError",
    "Station",
    "StationKind",
    "StationPose",
    "Turnaround",
    "Vertex",
    "Wall",
    "angle_between",
    "heading_at",
    "load_map",
    "parse_map",
    "tape_clearance_m",
]


class MapError(TowFleetError, ValueError):
    """A map file that cannot be used, with a reason naming the file and field."""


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
    turnarounds: list[Turnaround] = []

    @model_validator(mode="after")
    def _cross_references(self) -> HospitalMap:
        """Every rule that needs more than one field; all problems are reported at once."""
        problems = map_problems(self)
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


def parse_map(data: Any, source: str = "<map>") -> HospitalMap:
    """Validate already-parsed map data; errors name ``source`` and the field."""
    if not isinstance(data, dict):
        raise MapError(f"{source}: the top level must be a mapping, got {type(data).__name__}")
    try:
        return HospitalMap.model_validate(data)
    except ValidationError as exc:
        problems = validation_problems(exc, HospitalMap)
        raise MapError(f"{source}: invalid map\n{problems}") from None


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
        raise MapError(f"{p}: not valid YAML{yaml_where(exc)}") from None
    return parse_map(data, str(p))
