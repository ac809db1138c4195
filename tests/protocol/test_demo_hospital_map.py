"""The shipped demo hospital has what a fleet demo needs, measured on its geometry."""

from __future__ import annotations

import colorsys
import itertools
import math
from collections import deque

import numpy as np
import pytest
from numpy.typing import NDArray

from protocol.geometry import FloatArray, Pose2D, project_onto_polyline, wrap_angle
from protocol.hospital_map import Fiducial, HospitalMap, Lane, heading_at, tape_clearance_m
from protocol.robot import CameraSpec
from routing import plan_route

SIDE_BY_SIDE_M = 0.10  # [m] centre-to-centre spacing of parallel tapes
SPACING_TOL_M = 0.005
TRANSFER_M = 0.15  # [m] lanes this close let a robot step across (routing/ uses the same)
STEP_M = 0.10  # [m] sampling of the lane being measured


def samples(lane: Lane) -> FloatArray:
    return lane.centreline[:: round(STEP_M / 0.01)]


def nearest(points: FloatArray, other: FloatArray) -> FloatArray:
    """Distance from each point to the closest sample of ``other``; inf beyond 1 m."""
    lo, hi = points.min(axis=0) - 1.0, points.max(axis=0) + 1.0
    other = other[np.all((other >= lo) & (other <= hi), axis=1)]
    if len(other) == 0:
        return np.full(len(points), np.inf)
    out = np.empty(len(points))
    for i in range(0, len(points), 256):
        chunk = points[i : i + 256]
        out[i : i + 256] = np.sqrt(((chunk[:, None, :] - other[None, :, :]) ** 2).sum(-1)).min(1)
    return out


@pytest.fixture(scope="module")
def spacing(demo_map: HospitalMap) -> dict[tuple[str, str], FloatArray]:
    """For each ordered lane pair (a, b): distance from a's samples to lane b."""
    return {
        (a.id, b.id): nearest(samples(a), b.centreline[::2])
        for a, b in itertools.permutations(demo_map.lanes, 2)
    }


def longest_run_m(mask: NDArray[np.bool_]) -> float:
    best = run = 0
    for flag in mask:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best * STEP_M


def test_floor_and_areas(demo_map: HospitalMap) -> None:
    width, height = demo_map.floor.size_m
    assert width >= 48.0 and height >= 32.0
    kinds = {a.name: a.kind for a in demo_map.areas}
    assert {
        "lobby": "lobby",
        "ward-a": "ward",
        "ward-b": "ward",
        "radiology": "radiology",
        "cardiology": "cardiology",
        "lab": "lab",
        "depot": "depot",
    }.items() <= kinds.items()


def _inside(polygon: list[tuple[float, float]], x: float, y: float) -> bool:
    """Even-odd rule point-in-polygon."""
    inside = False
    for (x0, y0), (x1, y1) in zip(polygon, polygon[1:] + polygon[:1], strict=True):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


def test_stations_by_kind_and_area(demo_map: HospitalMap) -> None:
    areas = {a.name: a for a in demo_map.areas}
    by_kind: dict[str, set[str]] = {}
    for st in demo_map.stations:
        assert st.area is not None
        assert _inside(areas[st.area].polygon, st.pose.x, st.pose.y), st.name
        by_kind.setdefault(st.kind, set()).add(areas[st.area].kind)
    assert by_kind["pickup"] == {"lobby", "ward"}
    pickups = [s for s in demo_map.stations if s.kind == "pickup"]
    assert {s.area for s in pickups} >= {"ward-a", "ward-b"}
    assert len(pickups) >= 20  # a fleet of twenty can each hold a ride (bench fleet)
    assert by_kind["destination"] == {"radiology", "cardiology", "lab"}
    assert sum(s.kind == "charger" for s in demo_map.stations) >= 3
    assert by_kind["charger"] == by_kind["depot"] == {"depot"}


def test_every_ride_leaves_its_pickup_the_way_the_pickup_faces(demo_map: HospitalMap) -> None:
    """A docked robot tows off straight ahead (on its tape or a neighbour beside it):
    no towing route may start behind it."""
    pickups = [s for s in demo_map.stations if s.kind == "pickup"]
    destinations = [s.name for s in demo_map.stations if s.kind == "destination"]
    for st in pickups:
        for goal in destinations:
            first = plan_route(demo_map, st.name, goal, mode="towing").legs[0]
            lane_heading = heading_at(demo_map.lane(first.lane_id), *first.start_xy)
            off = lane_heading + (0.0 if first.direction == 1 else math.pi) - st.pose.yaw_rad
            assert math.cos(off) > 0.9, f"{st.name} -> {goal} leaves backwards"


def test_tape_colors_are_distinct_saturated_hues(demo_map: HospitalMap) -> None:
    rgb = {lane.color: lane.rgb for lane in demo_map.lanes}
    assert {"red", "yellow"} <= rgb.keys() and len(rgb) >= 4
    assert all(lane.rgb == rgb[lane.color] for lane in demo_map.lanes)  # one RGB per colour
    hsv = {c: colorsys.rgb_to_hsv(*(v / 255 for v in value)) for c, value in rgb.items()}
    assert all(s >= 0.6 and v >= 0.55 for _, s, v in hsv.values())
    hue = {c: h * 360 for c, (h, _, _) in hsv.items()}
    assert hue["red"] < 10 or hue["red"] > 350
    for a, b in itertools.combinations(hue, 2):
        gap = abs(hue[a] - hue[b])
        assert min(gap, 360 - gap) >= 30, (a, b)


def test_two_and_three_tapes_run_side_by_side(
    demo_map: HospitalMap, spacing: dict[tuple[str, str], FloatArray]
) -> None:
    at_spacing = {k: np.abs(d - SIDE_BY_SIDE_M) < SPACING_TOL_M for k, d in spacing.items()}
    pairs = [k for k, m in at_spacing.items() if longest_run_m(m) >= 3.0]
    assert len(pairs) >= 8  # ordered pairs: at least four bundles of two
    triples = 0
    for lane in demo_map.lanes:
        others = [b.id for b in demo_map.lanes if b.id != lane.id]
        for b, c in itertools.combinations(others, 2):
            both = at_spacing[(lane.id, b)] & at_spacing[(lane.id, c)]
            triples += longest_run_m(both) >= 3.0
    assert triples >= 2  # a middle tape with one neighbour on each side, 0.10 m away


def test_tapes_never_touch(spacing: dict[tuple[str, str], FloatArray]) -> None:
    closest = min(float(d.min()) for d in spacing.values())
    assert closest == pytest.approx(SIDE_BY_SIDE_M, abs=SPACING_TOL_M)


def _turns(lane: Lane) -> list[tuple[int, float]]:
    pts = np.array([[v.x, v.y] for v in lane.path])
    out = []
    for i in range(1, len(pts) - 1):
        a, b = pts[i] - pts[i - 1], pts[i + 1] - pts[i]
        out.append((i, wrap_angle(math.atan2(b[1], b[0]) - math.atan2(a[1], a[0]))))
    return out


def test_sharp_corners_curves_and_t_splits(demo_map: HospitalMap) -> None:
    sharp, curves, splits = 0, 0, 0
    for lane in demo_map.lanes:
        for i, turn in _turns(lane):
            v = lane.path[i]
            if v.arc_radius_m is not None:
                curves += 1
                continue
            assert abs(turn) == pytest.approx(math.pi / 2, abs=1e-6)
            sharp += 1
            # a split: another tape passes straight by, 0.10 m away, 1 m before and after
            p = np.array([v.x, v.y])
            back = p - np.array([lane.path[i - 1].x, lane.path[i - 1].y])
            d = back / np.linalg.norm(back)
            for other in demo_map.lanes:
                if other.id != lane.id:
                    near = nearest(np.array([p - d, p + d]), other.centreline)
                    splits += bool(np.all(np.abs(near - SIDE_BY_SIDE_M) < SPACING_TOL_M))
    assert sharp >= 8 and curves >= 1 and splits >= 3


def test_lanes_connect_every_station(
    demo_map: HospitalMap, spacing: dict[tuple[str, str], FloatArray]
) -> None:
    touching = {k for k, d in spacing.items() if d.min() <= TRANSFER_M}
    reached, todo = {demo_map.lanes[0].id}, deque([demo_map.lanes[0].id])
    while todo:
        a = todo.popleft()
        for b in {b for x, b in touching if x == a} - reached:
            reached.add(b)
            todo.append(b)
    assert reached == {lane.id for lane in demo_map.lanes}


def test_straight_lane_before_and_after_each_station(demo_map: HospitalMap) -> None:
    for st in demo_map.stations:
        line = demo_map.lane(st.lane).centreline
        _, s0, heading = project_onto_polyline(line, np.array([st.pose.x, st.pose.y]))
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
        assert 1.5 <= s0 <= s[-1] - 1.5, st.name
        window = line[np.abs(s - s0) <= 1.5]
        normal = np.array([-math.sin(heading), math.cos(heading)])
        offsets = (window - np.array([st.pose.x, st.pose.y])) @ normal
        assert np.abs(offsets).max() < 0.005, st.name


def _wall_distance(points: FloatArray, wall: FloatArray) -> float:
    best = math.inf
    for a, b in itertools.pairwise(wall):
        t = np.clip((points - a) @ (b - a) / float((b - a) @ (b - a)), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + t[:, None] * (b - a) - points).T).min()))
    return best


def test_lanes_keep_clear_of_walls(demo_map: HospitalMap) -> None:
    """A robot (0.46 m wide) centred on any tape clears every wall (0.15 m thick)."""
    for lane in demo_map.lanes:
        pts = samples(lane)
        for wall in demo_map.walls:
            assert _wall_distance(pts, np.array(wall.points)) >= 0.45, lane.id


def _in_view(robot: Pose2D, tag: Fiducial, camera: CameraSpec) -> bool:
    """All four tag corners project into the image of ``camera`` on a robot at ``robot``."""
    half = tag.size_m / 2
    corners = Pose2D(tag.x, tag.y, tag.yaw_rad).apply(
        np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    )
    local = robot.inverse().apply(corners)
    pitch = camera.pitch_down_rad
    fwd = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    right = np.array([0.0, -1.0, 0.0])
    down = np.cross(fwd, right)
    rays = np.column_stack([local, np.zeros(4)]) - [
        camera.mount_x_m,
        camera.mount_y_m,
        camera.mount_z_m,
    ]
    depth = rays @ fwd
    u = camera.fx_px * (rays @ right) / depth + camera.cx_px
    v = camera.fy_px * (rays @ down) / depth + camera.cy_px
    return bool(
        np.all(depth > 0)
        and np.all((u >= 0) & (u < camera.width_px))
        and np.all((v >= 0) & (v < camera.height_px))
    )


def test_fiducials_lie_beside_the_tapes(demo_map: HospitalMap) -> None:
    assert demo_map.fiducial_dictionary == "DICT_4X4_50"
    ids = [f.id for f in demo_map.fiducials]
    assert len(set(ids)) == len(ids) and max(ids) < 50
    for tag in demo_map.fiducials:
        assert tag.size_m == 0.15
        assert min(tape_clearance_m(lane, tag) for lane in demo_map.lanes) >= 0.04, tag.id
        centre = np.array([[tag.x, tag.y]])
        to_tape = min(float(nearest(centre, lane.centreline)[0]) for lane in demo_map.lanes)
        assert 0.25 <= to_tape <= 0.32, tag.id


def test_docked_robot_sees_its_station_tag(demo_map: HospitalMap) -> None:
    camera = CameraSpec()
    for st in demo_map.stations:
        assert any(_in_view(st.pose.pose(), f, camera) for f in demo_map.fiducials), st.name


def _curve_ends_m(lane: Lane, i: int, s: FloatArray) -> tuple[float, float]:
    """Arc lengths where the turn at vertex i begins and ends (equal for a sharp corner)."""
    v, line = lane.path[i], lane.centreline
    s_vertex = float(s[np.argmin(np.hypot(*(line - [v.x, v.y]).T))])
    if v.arc_radius_m is None:
        return s_vertex, s_vertex
    arc_m = abs(dict(_turns(lane))[i]) * v.arc_radius_m
    return s_vertex - arc_m / 2, s_vertex + arc_m / 2


@pytest.mark.slow
def test_every_corner_has_a_tag_seen_on_the_approach(demo_map: HospitalMap) -> None:
    """A robot 0.5..1.5 m before a corner, from either side, facing it, sees a tag."""
    camera = CameraSpec()
    for lane in demo_map.lanes:
        line = lane.centreline
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
        for i, _ in _turns(lane):
            enter_m, leave_m = _curve_ends_m(lane, i, s)
            for sign, s_turn in ((1, enter_m), (-1, leave_m)):
                seen = False
                for back_m in np.arange(0.5, 1.6, 0.1):
                    k = int(np.clip(np.searchsorted(s, s_turn - sign * back_m), 0, len(s) - 2))
                    heading = math.atan2(*(sign * (line[k + 1] - line[k]))[::-1])
                    robot = Pose2D(float(line[k, 0]), float(line[k, 1]), heading)
                    seen |= any(_in_view(robot, f, camera) for f in demo_map.fiducials)
                assert seen, f"{lane.id} vertex {i}, approached {'forward' if sign > 0 else 'back'}"
