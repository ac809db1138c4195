"""Scene geometry: quaternions, robot and chair frames, route legs, trail colours."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG, CameraSpec, DockSpec, MecanumSpec
from web.avatar import smooth_pose
from web.floor import render_floor
from web.models import RouteLeg
from web.parts import (
    chair_in_robot,
    chair_waiting_at,
    fits_expander,
    robot_parts,
    wheelchair_parts,
    yaw_quat,
)
from web.route import arrow_marks, chevrons, fade_colors, lane_between, resolve_leg

angles = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)


def _rotate(q: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


@given(angles)
def test_yaw_quat_is_a_unit_rotation_about_z(yaw: float) -> None:
    q = yaw_quat(yaw)
    assert math.fsum(c * c for c in q) == pytest.approx(1.0)
    assert _rotate(q, np.array([1.0, 0.0, 0.0]))[:2] == pytest.approx(
        [math.cos(yaw), math.sin(yaw)], abs=1e-9
    )


@given(angles, st.floats(-50, 50), st.floats(-50, 50))
def test_waiting_chair_is_where_the_docked_chair_will_be(yaw: float, x: float, y: float) -> None:
    model = WHEELCHAIR_CATALOG["extra-wide-26"]
    station = Pose2D(x, y, yaw)
    chair = chair_waiting_at(station, model)
    # the robot docked at the station pose has its centre at (l_v, 0) in W
    robot_in_w = chair.inverse().compose(station)
    assert (robot_in_w.x_m, robot_in_w.y_m) == pytest.approx((model.l_v_m, 0.0), abs=1e-9)
    assert abs(robot_in_w.yaw_rad) < 1e-9
    assert chair_in_robot(model) == Pose2D(-model.l_v_m, 0.0, 0.0)


def test_robot_wheels_sit_at_the_mecanum_corners() -> None:
    drive = MecanumSpec()
    wheels = {
        p.name: p
        for p in robot_parts(drive, CameraSpec(), body_rgb=(1, 2, 3))
        if p.name.startswith("wheel")
    }
    expected = {1: (0.2, 0.18), 2: (0.2, -0.18), 3: (-0.2, 0.18), 4: (-0.2, -0.18)}
    for number, xy in expected.items():
        part = wheels[f"wheel_{number}"]
        assert part.position_m[:2] == pytest.approx(xy)
        assert part.position_m[2] == pytest.approx(drive.wheel_radius_m)  # touching the floor


def test_chair_casters_follow_the_model() -> None:
    model = WHEELCHAIR_CATALOG["transport-compact"]
    parts = {p.name: p for p in wheelchair_parts(model)}
    assert parts["caster_left"].position_m[:2] == pytest.approx((0.38, 0.17))
    assert parts["wheel_right"].position_m == pytest.approx((0.0, -0.25, 0.16))


def test_lane_between_cuts_the_curve_in_travel_order(small_map: HospitalMap) -> None:
    lane = small_map.lane("blue-main")
    piece = lane_between(lane, np.array([4.0, 2.0]), np.array([10.0, 6.0]))
    assert piece[0] == pytest.approx([4.0, 2.0], abs=1e-6)
    assert piece[-1] == pytest.approx([10.0, 6.0], abs=1e-6)
    # it follows the 1 m fillet at (10, 2): the corner itself is never visited
    assert np.min(np.linalg.norm(piece - [10.0, 2.0], axis=1)) > 0.35
    back = lane_between(lane, np.array([10.0, 6.0]), np.array([4.0, 2.0]))
    assert back == pytest.approx(piece[::-1])


def test_resolve_leg_from_stations_points_or_nothing(small_map: HospitalMap) -> None:
    by_station = resolve_leg(small_map, RouteLeg(color="red", start="Lab", end=(2.0, 5.0)))
    assert by_station is not None and by_station.rgb == (215, 40, 40)
    assert by_station.points[0] == pytest.approx([9.0, 5.0]) and by_station.points[
        -1
    ] == pytest.approx([2.0, 5.0])
    given_points = resolve_leg(
        None, RouteLeg(color="green", points=[(0, 0), (1, float("nan")), (2, 0)])
    )
    assert given_points is not None and given_points.points.tolist() == [[0, 0], [2, 0]]
    assert resolve_leg(small_map, RouteLeg(color="red", start="Nowhere", end="Lab")) is None


def test_arrow_marks_are_spaced_along_the_path() -> None:
    marks = arrow_marks(np.array([[0.0, 0.0], [6.0, 0.0]]), spacing_m=1.5)
    assert marks[:, 0, 0] == pytest.approx([0.75, 2.25, 3.75, 5.25])
    assert marks[:, 1, 0] - marks[:, 0, 0] == pytest.approx([0.25] * 4)
    assert len(arrow_marks(np.array([[0.0, 0.0], [0.2, 0.0]]))) == 0


def test_a_chevron_points_along_its_arrow() -> None:
    marks = np.array([[[1.0, 0.0], [1.0, 0.25]]])  # heading +y
    left, right = chevrons(marks)
    assert left[0] == pytest.approx((0.88, 0.0)) and right[0] == pytest.approx((1.12, 0.0))
    assert left[1] == pytest.approx((1.0, 0.25)) and right[1] == pytest.approx((1.0, 0.25))


def test_fade_runs_from_robot_colour_to_floor() -> None:
    colors = fade_colors((200, 0, 0), (100, 100, 100), np.array([1.0, 0.5, 0.0, -1.0]))
    assert colors.tolist() == [[200, 0, 0], [150, 50, 50], [100, 100, 100], [100, 100, 100]]


def test_smooth_pose_converges_and_wraps_yaw() -> None:
    shown = Pose2D(0.0, 0.0, math.pi - 0.1)
    target = Pose2D(0.5, 0.0, -math.pi + 0.1)  # 0.2 rad across the +-pi seam
    step = smooth_pose(shown, target, dt_s=0.08, tau_s=0.08)
    assert step.x_m == pytest.approx(0.5 * (1 - math.exp(-1)))
    assert abs(step.yaw_rad) > math.pi - 0.1  # went the short way, across pi
    for _ in range(40):
        shown = smooth_pose(shown, target, dt_s=0.066, tau_s=0.08)
    assert shown.distance_to(target) < 1e-4


def test_floor_texture_draws_lanes_in_their_colour(small_map: HospitalMap) -> None:
    floor = render_floor(small_map)
    k = floor.px_per_m
    assert floor.rgb.shape == (round(8 * k), round(12 * k), 3)

    def at(x: float, y: float) -> tuple[int, ...]:
        return tuple(int(c) for c in floor.rgb[int(y * k), int(x * k)])

    assert at(6.0, 2.0) == (30, 90, 220)  # on the blue tape
    assert at(6.0, 5.0) == (215, 40, 40)  # on the red tape
    assert at(10.0, 4.5) == (30, 90, 220)  # the blue lane after its corner, heading +y
    assert at(6.0, 3.6) != (30, 90, 220)  # off the tape


def test_only_chairs_within_the_expander_span_fit() -> None:
    dock = DockSpec()  # pads span 0.56 m at the end of travel
    fits = {name for name, m in WHEELCHAIR_CATALOG.items() if fits_expander(m, dock)}
    assert fits == {"standard-18", "transport-compact", "bariatric-22"}  # 0.40, 0.34, 0.50 m
    assert fits_expander(WHEELCHAIR_CATALOG["extra-wide-26"], DockSpec(expander_max_span_m=0.7))
