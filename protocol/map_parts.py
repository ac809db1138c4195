"""The parts of a hospital map (docs/map-format.md): floor, walls, areas, lanes,
stations, fiducials and courses, with the geometry the map's rules are written in.

``protocol.hospital_map`` assembles them into ``HospitalMap`` and re-exports
them; ``protocol.map_checks`` holds the rules that span several parts.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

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
# [m] room to turn a towed chair around: pivoting about its main axle, the largest catalog
# chair's robot sweeps 1.04 m (its front corners), plus 0.05 m the area's centre may lie off
# the lane and 0.05 m the tow may stop short of or past it
TURNAROUND_MIN_RADIUS_M = 1.15
TURNAROUND_LANE_TOLERANCE_M = 0.05  # [m] a turn-around's centre lies this close to a lane

RGB = Annotated[tuple[int, int, int], Field(description="8-bit sRGB colour")]
StationKind = Literal["pickup", "destination", "depot", "charger"]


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


class FlecksSpec(_Model):
    """Speckled vinyl: small round flecks of a few colours strewn over the tiles."""

    density_per_m2: float = Field(gt=0.0, le=20000.0, description="flecks per square metre")
    size_m: float = Field(0.012, ge=0.002, le=0.05, description="fleck diameter")
    rgb: list[RGB] = Field(min_length=1, max_length=8, description="each fleck one of these")

    @field_validator("rgb")
    @classmethod
    def _each_rgb(cls, v: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
        return [_check_rgb(c) for c in v]


class FloorSpec(_Model):
    size_m: tuple[float, float] = Field(description="floor extent (x, y); origin at a corner")
    tile_size_m: float = Field(0.6, gt=0.05, le=2.0)
    tile_rgb: RGB = (206, 204, 197)
    checker_rgb: RGB | None = Field(
        None, description="every other tile this colour (a checkerboard with tile_rgb)"
    )
    tile_rgb_jitter: int = Field(6, ge=0, le=60, description="per-tile brightness spread")
    grout_rgb: RGB = (150, 147, 140)
    grout_width_m: float = Field(0.006, ge=0.0, le=0.05)
    stain_density_per_m2: float = Field(0.04, ge=0.0, le=5.0)
    flecks: FlecksSpec | None = None
    seed: int = 0
    lights: LightsSpec = LightsSpec()

    @field_validator("size_m")
    @classmethod
    def _positive_size(cls, v: tuple[float, float]) -> tuple[float, float]:
        if v[0] <= 0 or v[1] <= 0 or v[0] > 500 or v[1] > 500:
            raise ValueError("both sides must be in (0, 500] metres")
        return v

    _rgb = field_validator("tile_rgb", "grout_rgb")(_check_rgb)

    @field_validator("checker_rgb")
    @classmethod
    def _checker(cls, v: tuple[int, int, int] | None) -> tuple[int, int, int] | None:
        return None if v is None else _check_rgb(v)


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


class Turnaround(_Model):
    """Room to turn a towed chair around: a disc of floor, free of walls, centred on a lane."""

    x: float
    y: float
    radius_m: float = Field(description="radius of the free disc")

    @field_validator("radius_m")
    @classmethod
    def _room_for_a_chair(cls, v: float) -> float:
        if not v >= TURNAROUND_MIN_RADIUS_M:
            raise ValueError(
                f"must be at least {TURNAROUND_MIN_RADIUS_M} m, the room a towed chair "
                "needs to turn around"
            )
        return v


class Course(_Model):
    """A named test course: follow ``lane`` from station ``start`` to station ``end``."""

    name: str = Field(min_length=1, pattern=r"^[a-z0-9][a-z0-9_-]*$")
    lane: str
    start: str
    end: str
    description: str = ""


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


def heading_at(lane: Lane, x: float, y: float) -> float:
    """Lane direction (rad) at the point of the lane closest to (x, y)."""
    return project_onto_polyline(lane.centreline, np.array([x, y]))[2]


def angle_between(a_rad: float, b_rad: float) -> float:
    return abs(math.atan2(math.sin(a_rad - b_rad), math.cos(a_rad - b_rad)))
