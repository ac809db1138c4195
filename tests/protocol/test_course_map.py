"""The shipped test courses: the shapes the benchmarks need, each on its own."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from protocol.geometry import FloatArray, project_onto_polyline, wrap_angle
from protocol.hospital_map import Course, HospitalMap, Lane, tape_clearance_m

COURSES = {"straight", "s-curve", "left-90", "right-90", "t-junction", "parallel"}


def arc_lengths(line: FloatArray) -> FloatArray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])


def station_s(hospital: HospitalMap, course: Course, name: str) -> float:
    st = hospital.station(name)
    line = hospital.lane(course.lane).centreline
    return project_onto_polyline(line, np.array([st.pose.x, st.pose.y]))[1]


def min_distance(a: FloatArray, b: FloatArray) -> float:
    a, b = a[::5], b[::5]  # 5 cm is plenty for metres of separation
    return float(np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)).min())


def turns(lane: Lane) -> list[tuple[float, float | None]]:
    """(signed turn angle, arc radius) of each interior vertex; + is a left turn."""
    pts = np.array([[v.x, v.y] for v in lane.path])
    d = np.diff(pts, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    return [
        (wrap_angle(float(heading[i] - heading[i - 1])), lane.path[i].arc_radius_m)
        for i in range(1, len(pts) - 1)
    ]


def test_every_course_is_present(course_map: HospitalMap) -> None:
    assert {c.name for c in course_map.courses} == COURSES


@pytest.mark.parametrize("name", sorted(COURSES))
def test_start_and_end_sit_on_the_course_lane(course_map: HospitalMap, name: str) -> None:
    course = course_map.course(name)
    lane = course_map.lane(course.lane)
    s_start = station_s(course_map, course, course.start)
    s_end = station_s(course_map, course, course.end)
    assert s_start >= 1.0 - 1e-6
    assert s_end <= lane.length_m - 0.5
    assert s_end - s_start >= 7.5  # metres of tape between start and end
    start = course_map.station(course.start)
    heading = project_onto_polyline(lane.centreline, np.array([start.pose.x, start.pose.y]))[2]
    assert abs(wrap_angle(start.pose.yaw_rad - heading)) < 1e-3  # faces along the course


def _course_lanes(hospital: HospitalMap) -> dict[str, list[Lane]]:
    """Each course's lanes: its own lane and every lane touching it."""
    out = {}
    for c in hospital.courses:
        own = hospital.lane(c.lane)
        out[c.name] = [
            lane
            for lane in hospital.lanes
            if lane.id == own.id or min_distance(lane.centreline, own.centreline) < 0.2
        ]
    return out


def test_courses_are_at_least_3_m_apart(course_map: HospitalMap) -> None:
    groups = _course_lanes(course_map)
    ids = [lane.id for lanes in groups.values() for lane in lanes]
    assert sorted(ids) == sorted(lane.id for lane in course_map.lanes)  # no lane shared or stray
    for a, b in itertools.combinations(groups, 2):
        for la, lb in itertools.product(groups[a], groups[b]):
            assert min_distance(la.centreline, lb.centreline) >= 3.0, (a, b)


def test_straight(course_map: HospitalMap) -> None:
    lane = course_map.lane(course_map.course("straight").lane)
    assert turns(lane) == []
    assert 7.5 <= lane.length_m - 2.0 <= 8.5


def test_s_curve_has_two_opposite_arcs(course_map: HospitalMap) -> None:
    (t1, r1), (t2, r2) = turns(course_map.lane(course_map.course("s-curve").lane))
    assert t1 * t2 < 0 and abs(t1) == pytest.approx(abs(t2))
    assert r1 is not None and r2 is not None and 1.0 <= r1 <= 1.5 and 1.0 <= r2 <= 1.5


@pytest.mark.parametrize(("name", "sign"), [("left-90", 1), ("right-90", -1)])
def test_sharp_corner_course(course_map: HospitalMap, name: str, sign: int) -> None:
    course = course_map.course(name)
    lane = course_map.lane(course.lane)
    ((turn, radius),) = turns(lane)
    assert radius is None and turn == pytest.approx(sign * math.pi / 2)
    corner = np.array([lane.path[1].x, lane.path[1].y])
    s_corner = project_onto_polyline(lane.centreline, corner)[1]
    assert s_corner - station_s(course_map, course, course.start) == pytest.approx(4.0, abs=0.5)
    assert station_s(course_map, course, course.end) - s_corner == pytest.approx(4.0, abs=0.5)


def test_t_junction_red_turns_while_yellow_goes_on(course_map: HospitalMap) -> None:
    course = course_map.course("t-junction")
    red = course_map.lane(course.lane)
    (yellow,) = [lane for lane in _course_lanes(course_map)["t-junction"] if lane.id != red.id]
    assert (red.color, yellow.color) == ("red", "yellow")
    ((turn, radius),) = turns(red)
    assert radius is None and abs(turn) == pytest.approx(math.pi / 2)
    assert turns(yellow) == []
    corner = np.array([red.path[1].x, red.path[1].y])
    before = red.centreline[red.centreline[:, 0] < corner[0] - 0.05]  # the shared stretch
    gaps = [abs(project_onto_polyline(yellow.centreline, p)[0]) for p in before[::10]]
    assert np.allclose(gaps, 0.10, atol=1e-3)
    yellow_end = np.array([yellow.path[-1].x, yellow.path[-1].y])
    assert project_onto_polyline(red.centreline, yellow_end)[0] != 0
    assert float(np.hypot(*(yellow_end - corner))) >= 2.0  # yellow carries on past the T


def test_parallel_follows_the_middle_of_three(course_map: HospitalMap) -> None:
    course = course_map.course("parallel")
    middle = course_map.lane(course.lane)
    others = [lane for lane in _course_lanes(course_map)["parallel"] if lane.id != middle.id]
    assert sorted(lane.color for lane in [middle, *others]) == ["blue", "red", "yellow"]
    s_start = station_s(course_map, course, course.start)
    s_end = station_s(course_map, course, course.end)
    s = arc_lengths(middle.centreline)
    between = middle.centreline[(s >= s_start) & (s <= s_end)][::10]
    sides = []
    for other in others:
        d = np.array([project_onto_polyline(other.centreline, p)[0] for p in between])
        assert np.allclose(np.abs(d), 0.10, atol=1e-3)
        sides.append(np.sign(d[0]))
    assert sorted(sides) == [-1.0, 1.0]  # one neighbour on each side
    assert any(r is not None for _, r in turns(middle))  # the bundle jogs sideways


def test_fiducials_mark_starts_ends_and_corners(course_map: HospitalMap) -> None:
    tags = np.array([[f.x, f.y] for f in course_map.fiducials])
    for st in course_map.stations:
        assert np.hypot(*(tags - [st.pose.x, st.pose.y]).T).min() <= 1.0, st.name
    for lane in course_map.lanes:
        for i, (turn, _) in enumerate(turns(lane), start=1):
            if abs(turn) > math.radians(45):
                corner = [lane.path[i].x, lane.path[i].y]
                assert np.hypot(*(tags - corner).T).min() <= 2.0, (lane.id, i)
    for tag in course_map.fiducials:
        assert min(tape_clearance_m(lane, tag) for lane in course_map.lanes) >= 0.04
