"""The D435i depth stream as a range profile: range limits, noise, holes, and a chair in view."""

from __future__ import annotations

import math

import numpy as np
import pytest
from kinematic_world import corridor_map

from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG, DepthSpec
from sim.depth import DepthSensor, chair_solids
from sim.hardware import SimHardware
from sim.wheelchair import Wheelchair
from sim.world import World

SPEC = DepthSpec()
ROBOT = (0.0, 0.0, 0.0)  # at the origin facing +x: the profile frame D sits at x = 0.26


def chair_facing_robot(
    model: str, caster_front_x_m: float, *, lateral_m: float = 0.0
) -> Wheelchair:
    """An as-catalogued chair facing the robot with its caster tyres' front at x."""
    m = WHEELCHAIR_CATALOG[model]
    w_x = caster_front_x_m + m.caster_offset_m + m.caster_radius_m  # W's x axis points at -x
    return Wheelchair("c", m, Pose2D(w_x, lateral_m, math.pi), seed=0, tolerance_m=0.0)


def caster_bins(sensor: DepthSensor, chair: Wheelchair, front_x_m: float) -> np.ndarray:
    """Bins whose true return is the tyres' front face."""
    true = sensor.true_ranges(ROBOT, [chair])
    face = (front_x_m - SPEC.mount_x_m) / np.cos(sensor.bearings_rad + sensor.bearing_error_rad)
    return np.nonzero(np.abs(true - face) < 1e-6)[0]


def frames(sensor: DepthSensor, chair: Wheelchair, n: int) -> np.ndarray:
    return np.vstack([sensor.read(i / SPEC.rate_hz, ROBOT, [chair]).ranges_m for i in range(n)])


def test_the_caster_tyres_show_at_their_true_distance_within_the_noise() -> None:
    sensor = DepthSensor(SPEC, seed=1)
    chair = chair_facing_robot("standard-18", 1.0)
    bins = caster_bins(sensor, chair, 1.0)
    assert len(bins) >= 20  # two 5 cm faces at 0.74 m, a quarter degree a bin
    readings = frames(sensor, chair, 40)[:, bins]
    true = sensor.true_ranges(ROBOT, [chair])[bins]
    sigma = SPEC.range_sigma_m(0.74)
    error = np.nanmedian(readings - true * sensor.scale, axis=0)
    assert np.all(np.abs(error) < 3.0 * sigma)
    # the calibration's scale error is the one systematic part, within its 3 sigma
    assert abs(np.nanmedian(readings / true) - 1.0) < 3.0 * SPEC.scale_calibration_sigma + 0.002


def test_noise_grows_with_range_squared() -> None:
    spreads = []
    for front_x in (0.8, 1.8):  # beyond 1.9 m the view's top edge is below the band
        sensor = DepthSensor(SPEC, seed=2)
        chair = chair_facing_robot("bariatric-22", front_x)
        bins = caster_bins(sensor, chair, front_x)
        readings = frames(sensor, chair, 60)[:, bins]
        true = sensor.true_ranges(ROBOT, [chair])[bins]
        residual = readings / sensor.scale - true
        residual = residual[np.isfinite(residual) & (np.abs(residual) < 0.05)]  # no flying pixels
        spreads.append((float(np.std(residual)), SPEC.range_sigma_m(float(np.median(true)))))
    (near, near_spec), (far, far_spec) = spreads
    assert near == pytest.approx(near_spec, rel=0.25)
    assert far == pytest.approx(far_spec, rel=0.25)
    assert far / near > 3.0  # (1.54 m / 0.54 m)^2 = 8 for the quadratic term, less the floor


def test_nothing_in_view_reads_clear_and_the_range_limits_hold() -> None:
    sensor = DepthSensor(SPEC, seed=3)
    empty = sensor.read(0.0, ROBOT, []).ranges_m
    seen = empty[np.isfinite(empty)]
    assert len(seen) <= 0.01 * len(empty)  # only the rare outliers return anything
    assert np.all(np.isposinf(empty) | np.isnan(empty) | (empty <= SPEC.max_range_m))
    far = sensor.read(1.0, ROBOT, [chair_facing_robot("standard-18", 3.6)]).ranges_m
    assert np.sum(np.isfinite(far)) <= 0.01 * len(far)  # beyond 3 m: clear, not a chair
    close = chair_facing_robot("standard-18", 0.40)  # tyres 14 cm from the optical centre
    near = sensor.read(2.0, ROBOT, [close]).ranges_m
    assert np.all(np.isnan(near[caster_bins(sensor, close, 0.40)]))


def test_holes_and_the_left_invalid_band_read_as_no_data() -> None:
    sensor = DepthSensor(SPEC, seed=4)
    chair = chair_facing_robot("standard-18", 1.0)
    readings = frames(sensor, chair, 80)[:, caster_bins(sensor, chair, 1.0)]
    holes = float(np.mean(np.isnan(readings)))
    assert holes == pytest.approx(SPEC.dropout_prob, abs=0.02)
    profile = sensor.read(100.0, ROBOT, [chair])
    band = profile.bearings_rad > SPEC.hfov_rad / 2.0 - SPEC.baseline_m / 0.48  # the floor's depth
    assert np.all(np.isnan(profile.ranges_m[band]))


def test_a_frame_is_computed_only_when_read_and_once_per_frame_period() -> None:
    world = World(corridor_map(), seed=0)
    world.add_robot("r1", Pose2D(10.0, 6.0, 0.0))
    world.place_wheelchair("standard-18", Pose2D(11.5, 6.0, math.pi))
    hw = SimHardware(world, "r1")
    world.run(1.0)
    depth = world.robot("r1").depth
    assert depth.frames_computed == 0  # a ride that never docks pays nothing
    first = hw.read_range_profile()
    again = hw.read_range_profile()
    assert again is first and depth.frames_computed == 1
    world.run(0.04)  # past the next frame's time
    later = hw.read_range_profile()
    assert later.seq == first.seq + 1 and depth.frames_computed == 2
    assert later.stamp_s == pytest.approx(later.seq / SPEC.rate_hz)


def test_a_main_wheel_is_a_stack_of_chords_of_its_circle() -> None:
    chair = chair_facing_robot("standard-18", 1.0)
    radius = chair.true_model.main_wheel_radius_m
    wheel = [s for s in chair_solids(chair) if s.x_m == 0.0 and s.y_m > 0]
    assert wheel[0].z0_m == 0.0 and wheel[-1].z1_m == pytest.approx(2.0 * radius)
    axle = next(s for s in wheel if s.z0_m <= radius <= s.z1_m)
    assert axle.half_x_m == pytest.approx(radius)
    assert wheel[0].half_x_m == pytest.approx(math.sqrt(radius**2 - (radius - 0.05) ** 2))
