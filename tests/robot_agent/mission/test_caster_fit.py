"""The caster-pair fit on synthetic range profiles: offset and yaw recovered, partial views."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.geometry import Pose2D, wrap_angle
from protocol.robot import WHEELCHAIR_CATALOG, DepthSpec, WheelchairModel
from robot_agent.mission.caster_fit import CasterFit, NoFit, fit_caster_pair, merge_profiles

SPEC = DepthSpec()
R_T_D = SPEC.robot_T_depth()
BEARINGS = SPEC.bearings_rad()
MODELS = [WHEELCHAIR_CATALOG[n] for n in ("standard-18", "transport-compact", "bariatric-22")]
TYRE_M = 0.05

Box = tuple[float, float, float, float]  # centre x, y in W, half extents along W's x, y


def chair_boxes(model: WheelchairModel, *, wheels: bool = True) -> list[Box]:
    """Caster tyres (and main wheels) seen from above, in W."""
    boxes = [
        (
            model.caster_offset_m,
            side * model.caster_spacing_m / 2,
            model.caster_radius_m,
            TYRE_M / 2,
        )
        for side in (1.0, -1.0)
    ]
    if wheels:
        boxes += [
            (0.0, side * model.main_wheel_track_m / 2, model.main_wheel_radius_m * 0.8, 0.0175)
            for side in (1.0, -1.0)
        ]
    return boxes


def synthetic_profile(
    w_in_r: Pose2D, boxes: list[Box], *, sigma_m: float, rng: np.random.Generator
) -> np.ndarray:
    """Ranges per bearing from D to the nearest box (slab method), with Gaussian noise."""
    w_in_d = R_T_D.inverse().compose(w_in_r)
    best = np.full(BEARINGS.shape, np.inf)
    for bx, by, hx, hy in boxes:
        centre = w_in_d.compose(Pose2D(bx, by, 0.0))
        c, s = math.cos(centre.yaw_rad), math.sin(centre.yaw_rad)
        ox, oy = -(c * centre.x_m + s * centre.y_m), -(-s * centre.x_m + c * centre.y_m)
        ux, uy = np.cos(BEARINGS - centre.yaw_rad), np.sin(BEARINGS - centre.yaw_rad)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.stack([(-hx - ox) / ux, (hx - ox) / ux, (-hy - oy) / uy, (hy - oy) / uy])
        enter = np.maximum(np.minimum(t[0], t[1]), np.minimum(t[2], t[3]))
        leave = np.minimum(np.maximum(t[0], t[1]), np.maximum(t[2], t[3]))
        best = np.minimum(best, np.where((enter <= leave) & (leave > 0), enter, np.inf))
    return np.where(np.isfinite(best), best + rng.normal(0.0, sigma_m, best.shape), np.inf)


def facing_chair(
    model: WheelchairModel, *, lateral_m: float, yaw_rad: float, ahead_m: float
) -> Pose2D:
    """W in R of a chair facing the robot, its caster midpoint ``ahead_m`` in front of the
    robot centre and ``lateral_m`` to the robot's left, turned ``yaw_rad``."""
    mid = Pose2D(ahead_m, lateral_m, math.pi + yaw_rad)
    return mid.compose(Pose2D(-model.caster_offset_m, 0.0, 0.0))


def fit(ranges: np.ndarray, models: list[WheelchairModel] = MODELS) -> CasterFit | NoFit:
    return fit_caster_pair(
        BEARINGS,
        ranges,
        r_T_d=R_T_D,
        models=models,
        expected_mid_r=(1.12, 0.0),
        search_radius_m=0.35,
    )


def mid_and_yaw_error(
    result: CasterFit, w_in_r: Pose2D, model: WheelchairModel
) -> tuple[float, float]:
    truth = w_in_r.compose(Pose2D(model.caster_offset_m, 0.0, 0.0))
    lateral = -math.sin(truth.yaw_rad) * (result.mid_x_m - truth.x_m) + math.cos(truth.yaw_rad) * (
        result.mid_y_m - truth.y_m
    )
    return lateral, wrap_angle(result.yaw_rad - truth.yaw_rad)


@settings(max_examples=60, deadline=None)
@given(
    model_index=st.integers(0, 2),
    lateral_m=st.floats(-0.15, 0.15),
    yaw_deg=st.floats(-10.0, 10.0),
    ahead_m=st.floats(1.0, 1.25),
    seed=st.integers(0, 2**16),
)
def test_offset_and_yaw_are_recovered_within_the_noise(
    model_index: int, lateral_m: float, yaw_deg: float, ahead_m: float, seed: int
) -> None:
    model = MODELS[model_index]
    w_in_r = facing_chair(
        model, lateral_m=lateral_m, yaw_rad=math.radians(yaw_deg), ahead_m=ahead_m
    )
    ranges = synthetic_profile(
        w_in_r, chair_boxes(model), sigma_m=0.003, rng=np.random.default_rng(seed)
    )
    result = fit(ranges)
    assert isinstance(result, CasterFit), result
    assert result.model.name == model.name  # the spacing named the model
    lateral, yaw = mid_and_yaw_error(result, w_in_r, model)
    assert abs(lateral) < 0.008
    assert abs(math.degrees(yaw)) < 1.0
    assert result.spacing_m == pytest.approx(model.caster_spacing_m, abs=0.015)


def test_the_docking_pose_is_l_v_ahead_of_the_main_axle_along_the_chair() -> None:
    model = WHEELCHAIR_CATALOG["standard-18"]
    w_in_r = facing_chair(model, lateral_m=0.06, yaw_rad=math.radians(5.0), ahead_m=1.1)
    ranges = synthetic_profile(
        w_in_r, chair_boxes(model), sigma_m=0.0005, rng=np.random.default_rng(0)
    )
    result = fit(ranges, [model])
    assert isinstance(result, CasterFit)
    dock = result.docking_pose()
    truth = w_in_r.compose(Pose2D(model.l_v_m, 0.0, 0.0))
    assert dock.distance_to(truth) < 0.004
    assert abs(wrap_angle(dock.yaw_rad - truth.yaw_rad)) < math.radians(0.3)


def test_a_caster_cut_by_the_view_is_placed_a_spacing_from_its_partner() -> None:
    model = WHEELCHAIR_CATALOG["bariatric-22"]
    w_in_r = facing_chair(model, lateral_m=0.0, yaw_rad=0.0, ahead_m=1.1)
    ranges = synthetic_profile(
        w_in_r, chair_boxes(model), sigma_m=0.002, rng=np.random.default_rng(1)
    )
    left_caster = np.nonzero(np.isfinite(ranges) & (BEARINGS < 0))[0]  # seen on the robot's right
    ranges[: left_caster[len(left_caster) // 3]] = np.nan  # the view ends inside the cluster
    result = fit(ranges, [model])
    assert isinstance(result, CasterFit), result
    assert not result.both_seen
    lateral, yaw = mid_and_yaw_error(result, w_in_r, model)
    assert abs(lateral) < 0.006 and abs(math.degrees(yaw)) < 1.0


def test_a_compact_chairs_main_wheels_are_not_taken_for_a_bariatric_chairs_casters() -> None:
    compact = WHEELCHAIR_CATALOG["transport-compact"]
    assert compact.main_wheel_track_m == WHEELCHAIR_CATALOG["bariatric-22"].caster_spacing_m
    w_in_r = facing_chair(compact, lateral_m=0.02, yaw_rad=0.0, ahead_m=1.1)
    ranges = synthetic_profile(
        w_in_r, chair_boxes(compact), sigma_m=0.002, rng=np.random.default_rng(2)
    )
    result = fit(ranges)
    assert isinstance(result, CasterFit) and result.model.name == "transport-compact"


def test_no_chair_in_view_says_what_was_seen() -> None:
    lone = [(1.2, 0.0, 0.075, 0.025)]  # one caster-sized object: a bin, a foot
    ranges = synthetic_profile(Pose2D(), lone, sigma_m=0.002, rng=np.random.default_rng(3))
    result = fit(ranges)
    assert isinstance(result, NoFit)
    assert result.reason.startswith("no caster pair in view: 1 caster-sized object within")


def test_merged_frames_drop_single_frame_holes_and_outliers() -> None:
    a = np.array([1.0, np.nan, 2.0, np.inf, np.nan])
    b = np.array([1.2, 1.5, 2.1, np.inf, np.nan])
    c = np.array([9.0, 1.4, 2.2, 0.5, np.nan])
    merged = merge_profiles([a, b, c])
    assert merged[0] == pytest.approx(1.2) and merged[1] == pytest.approx(1.45)
    assert merged[2] == pytest.approx(2.1) and np.isposinf(merged[3]) and np.isnan(merged[4])
