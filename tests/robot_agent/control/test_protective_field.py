"""The protective field's maths: the stop distance, the swept corridor, the guesses, and
its rulings from slowing to held, blocked and clear again."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.robot import DepthSpec
from robot_agent.control.protective_field import (
    FieldSettings,
    ProtectiveField,
    comfort_stop_distance_m,
    corridor_distances_m,
    guess_kind,
)
from robot_agent.hardware import RangeProfile
from sim.depth import DepthSensor


def test_the_comfort_stop_is_the_s_curve_distance() -> None:
    assert comfort_stop_distance_m(0.6, 0.5, 1.0) == pytest.approx(0.36 + 0.15)
    assert comfort_stop_distance_m(0.0, 0.5, 1.0) == 0.0
    # already braking at the limit: the ramp-up is saved
    braking = comfort_stop_distance_m(0.6, 0.5, 1.0, braking_mps2=0.5)
    assert braking < comfort_stop_distance_m(0.6, 0.5, 1.0)
    # hold 0.5 m/s^2 until 0.125 m/s (= a^2 / 2j) is left, then ramp off: a^3 / (6 j^2)
    assert braking == pytest.approx((0.36 - 0.125**2) / (2 * 0.5) + 0.5**3 / 6.0)


def test_the_corridor_follows_the_driven_arc() -> None:
    straight = corridor_distances_m(
        np.array([[1.0, 0.1], [1.0, 0.6], [-1.0, 0.0]]),
        curvature_per_m=0.0,
        half_width_m=0.4,
        front_m=0.28,
    )
    assert straight.tolist() == pytest.approx([0.72])
    # a left turn of radius 2 m: a point a quarter circle on is pi m along it
    arc = corridor_distances_m(
        np.array([[2.0, 2.0], [2.0, 0.0]]), curvature_per_m=0.5, half_width_m=0.3, front_m=0.0
    )
    assert arc.tolist() == pytest.approx([math.pi])
    right = corridor_distances_m(
        np.array([[2.0, -2.0]]), curvature_per_m=-0.5, half_width_m=0.3, front_m=0.0
    )
    assert right.tolist() == pytest.approx([math.pi])


def _arc_points(centre_x: float, radius: float) -> np.ndarray:
    a = np.linspace(math.pi - 1.2, math.pi + 1.2, 40)
    return np.column_stack([centre_x + radius * np.cos(a), radius * np.sin(a)])


def test_a_round_silhouette_is_a_person_a_wide_flat_face_an_object() -> None:
    person = _arc_points(1.5, 0.3)
    assert guess_kind(person, 1.2 - 0.28, 0.28) == "person"
    wall = np.column_stack([np.full(40, 1.5), np.linspace(-0.45, 0.45, 40)])
    assert guess_kind(wall, 1.5 - 0.28, 0.28) == "object"
    robot_face = np.column_stack([np.full(20, 1.5), np.linspace(-0.23, 0.23, 20)])
    assert guess_kind(robot_face, 1.5 - 0.28, 0.28) == "obstacle"


def test_a_stop_is_held_reported_blocked_and_released_after_the_settle() -> None:
    field = ProtectiveField(DepthSpec(), FieldSettings(blocked_after_s=10.0, settle_s=1.0))
    cmd = field.update(0.0, 1.5, speed_mps=0.6, travelled_m=0.0, planned_m=None)
    assert cmd.mode == "slowing" and cmd.free_m == pytest.approx(1.1)
    cmd = field.update(0.1, None, speed_mps=0.6, travelled_m=0.06, planned_m=None)
    assert cmd.free_m == pytest.approx(1.04)  # the last frame, less what was driven since
    # too close for a comfort stop at 0.6 m/s: brake hard
    cmd = field.update(0.2, 0.4, speed_mps=0.6, travelled_m=0.12, planned_m=None)
    assert cmd.emergency and field.drain()[0].kind == "emergency_stop"
    field.stopped(0.5)
    for k in range(1, 120):
        cmd = field.update(0.5 + 0.1 * k, 0.3, speed_mps=0.0, travelled_m=0.3, planned_m=None)
    assert cmd.mode == "held"
    (blocked,) = field.drain()
    assert blocked.kind == "blocked" and blocked.held_s == pytest.approx(10.0, abs=0.11)
    t = 12.5
    cmd = field.update(t, math.inf, speed_mps=0.0, travelled_m=0.3, planned_m=None)
    assert cmd.mode == "held"  # clear, but not yet for the settle
    cmd = field.update(t + 1.0, None, speed_mps=0.0, travelled_m=0.3, planned_m=None)
    assert cmd.mode == "clear" and cmd.free_m is None
    (unblocked,) = field.drain()
    assert unblocked.kind == "unblocked" and unblocked.held_s == pytest.approx(13.0)


def test_a_planned_stop_short_of_the_obstacle_is_left_alone() -> None:
    field = ProtectiveField(DepthSpec())
    cmd = field.update(0.0, 0.6, speed_mps=0.2, travelled_m=0.0, planned_m=0.3)
    assert cmd.mode == "clear"  # the station stop ends 0.3 m short of the chair behind it


def _profile(ranges: np.ndarray, spec: DepthSpec) -> RangeProfile:
    return RangeProfile(spec.bearings_rad(), ranges, 0.0, 0)


def _nearest_bin(spec: DepthSpec, bearing_rad: float) -> int:
    return int(np.argmin(np.abs(spec.bearings_rad() - bearing_rad)))


def test_isolated_returns_in_the_corridor_are_outliers_not_an_obstacle() -> None:
    spec = DepthSpec()
    field = ProtectiveField(spec)
    ranges = np.full(len(spec.bearings_rad()), np.inf)
    for bearing_deg, r in ((8.4, 0.25), (12.6, 0.55), (33.1, 0.56)):  # a frame seen towing
        ranges[_nearest_bin(spec, math.radians(bearing_deg))] = r
    clearance = field.measure(
        _profile(ranges, spec), curvature_per_m=0.03, half_width_m=0.33, front_m=0.28
    )
    assert clearance == math.inf  # three outliers, each unconfirmed by its neighbours
    # a 2.5 cm tube 1 m ahead spans about six bins: seen, at its range
    tube = ranges.copy()
    centre = _nearest_bin(spec, 0.0)
    tube[centre - 3 : centre + 3] = 1.0 + np.array([0.004, -0.003, 0.0, 0.002, -0.004, 0.001])
    tube[centre] = np.nan  # a hole in it
    clearance = field.measure(
        _profile(tube, spec), curvature_per_m=0.0, half_width_m=0.33, front_m=0.28
    )
    assert clearance == pytest.approx(spec.mount_x_m + 1.0 - 0.28, abs=0.01)


def test_an_empty_floor_never_puts_anything_in_the_field() -> None:
    spec = DepthSpec()
    sensor = DepthSensor(spec, seed=1)
    field = ProtectiveField(spec)
    seen = [
        field.measure(
            sensor.read(k / spec.rate_hz, (0.0, 0.0, 0.0), []),
            curvature_per_m=0.0,
            half_width_m=0.33,
            front_m=0.28,
        )
        for k in range(2500)
    ]
    # outliers (0.2 % of bins) and holes only: without the neighbour check about ten of
    # these frames held three returns in the corridor, and one stopped the robot hard
    assert [c for c in seen if math.isfinite(c)] == []
