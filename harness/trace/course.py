"""Which lane to follow, from where to where: a named course or colour + stations."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.errors import HarnessError
from protocol.geometry import Pose2D, project_onto_polyline
from protocol.hospital_map import HospitalMap, Lane, Station


class CourseError(HarnessError, ValueError):
    """A course request that names something the map does not have."""


@dataclass(frozen=True, slots=True)
class CourseSpec:
    hospital: HospitalMap
    name: str
    lane: Lane
    start: Station
    end: Station

    @property
    def direction(self) -> int:
        """+1 when start -> end runs along the lane's polyline, -1 against it."""
        return 1 if self.start_s_m <= self.end_s_m else -1

    @property
    def start_s_m(self) -> float:
        return _s_of(self.lane, self.start)

    @property
    def end_s_m(self) -> float:
        return _s_of(self.lane, self.end)

    def start_pose(self) -> Pose2D:
        """The start station's pose, facing toward the end station along the lane."""
        pose = self.start.pose.pose()
        _, _, heading = project_onto_polyline(self.lane.centreline, np.array([pose.x_m, pose.y_m]))
        if self.direction < 0:
            heading += math.pi
        return Pose2D(pose.x_m, pose.y_m, math.atan2(math.sin(heading), math.cos(heading)))


def _s_of(lane: Lane, station: Station) -> float:
    return project_onto_polyline(lane.centreline, np.array([station.pose.x, station.pose.y]))[1]


def _station(hospital: HospitalMap, name: str, field: str) -> Station:
    try:
        return hospital.station(name)
    except KeyError:
        known = ", ".join(s.name for s in hospital.stations)
        raise CourseError(f"{field}: unknown station {name!r} (known: {known})") from None


def resolve_course(
    hospital: HospitalMap,
    *,
    course: str | None = None,
    color: str | None = None,
    start: str | None = None,
    end: str | None = None,
) -> CourseSpec:
    """Either ``course`` (a map course) or ``color`` with ``start`` and ``end`` stations."""
    if course is not None:
        try:
            c = hospital.course(course)
        except KeyError:
            known = ", ".join(x.name for x in hospital.courses) or "none in this map"
            raise CourseError(f"--course: unknown course {course!r} (known: {known})") from None
        return CourseSpec(
            hospital,
            c.name,
            hospital.lane(c.lane),
            _station(hospital, c.start, "start"),
            _station(hospital, c.end, "end"),
        )
    if color is None or start is None or end is None:
        raise CourseError("give --course NAME, or --color C with --from STATION --to STATION")
    a = _station(hospital, start, "--from")
    b = _station(hospital, end, "--to")
    lanes = hospital.lanes_of_color(color)
    if not lanes:
        colors = sorted({lane.color for lane in hospital.lanes})
        raise CourseError(f"--color: no lane of colour {color!r} (colours: {', '.join(colors)})")
    for lane in lanes:
        if _on_lane(lane, a) and _on_lane(lane, b):
            return CourseSpec(hospital, f"{color}:{start}->{end}", lane, a, b)
    raise CourseError(
        f"--from/--to: no single {color} lane passes both {start!r} and {end!r}; "
        "lane tracing follows one lane (use `towfleet simulate` for routes with transfers)"
    )


def _on_lane(lane: Lane, station: Station, tolerance_m: float = 0.05) -> bool:
    dist, _, _ = project_onto_polyline(lane.centreline, np.array([station.pose.x, station.pose.y]))
    return abs(dist) <= tolerance_m
