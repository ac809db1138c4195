"""Lighting presets: dim is darker, glare is brighter and moves with the camera,
harsh has shadows, exposure and white balance drift, noise has its sigma."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import cast

import numpy as np
import pytest

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, parse_map
from protocol.robot import CameraSpec
from sim.camera import CameraRenderer
from sim.floor import FloorRaster
from sim.lighting import (
    LIGHTING_PRESETS,
    PRESET_PARAMS,
    LightingPreset,
    light_positions,
    light_strengths,
    lighting_params,
)
from sim.render.effects import ColourDrift
from sim.render.illumination import bake_lighting, illumination_field

CAMERA_TO_MIRROR = 0.4 / (0.4 + 2.8)  # h / (h + H): lens at 0.40 m, ceiling at 2.8 m


def strongest_light(hospital: HospitalMap) -> np.ndarray:
    """The brightest light with x >= 4.5 m (room for the robot 4 m behind it)."""
    lights, power = light_positions(hospital), light_strengths(hospital)
    power = np.where(lights[:, 0] >= 4.5, power, -1.0)
    return lights[int(np.argmax(power))]


def glare_pose(hospital: HospitalMap) -> tuple[Pose2D, np.ndarray]:
    """Robot 4 m behind the light facing it, and the light's mirror point on the floor.

    The optical centre is 0.26 m ahead of the robot centre, so 3.74 m from the light;
    the mirror point is 3.74 m * h / (h + H) = 0.47 m ahead of the lens.
    """
    light = strongest_light(hospital)
    pose = Pose2D(float(light[0]) - 4.0, float(light[1]), 0.0)
    return pose, np.array([light[0] - 4.0 + 0.26 + 3.74 * CAMERA_TO_MIRROR, light[1]])


@pytest.fixture(scope="module")
def hospital() -> HospitalMap:
    return parse_map(
        {
            "format_version": 1,
            "name": "unit-lighting",
            "floor": {"size_m": [9.0, 6.0], "seed": 4},
            "walls": [{"points": [[0.1, 5.9], [8.9, 5.9]], "thickness_m": 0.15}],
            "lanes": [
                {
                    "id": "red",
                    "color": "red",
                    "rgb": [200, 30, 35],
                    "path": [[0.3, 3.0], [8.5, 3.0]],
                }
            ],
        },
        "unit-lighting",
    )


@pytest.fixture(scope="module")
def floor(hospital: HospitalMap) -> FloorRaster:
    return FloorRaster.from_map(hospital)


def renderer(
    hospital: HospitalMap, floor: FloorRaster, preset: str, seed: int = 0
) -> CameraRenderer:
    lighting = cast(LightingPreset, preset)
    return CameraRenderer(hospital, CameraSpec(), lighting=lighting, seed=seed, floor=floor)


def grey(frame: np.ndarray) -> np.ndarray:
    return frame.astype(np.float64).mean(axis=2)


def test_the_four_presets_exist() -> None:
    assert LIGHTING_PRESETS == ("nominal", "dim", "glare", "harsh")
    assert set(PRESET_PARAMS) == set(LIGHTING_PRESETS)
    with pytest.raises(ValueError, match="unknown lighting preset 'night'"):
        lighting_params("night")


def test_dim_is_darker_and_warmer_than_nominal(hospital: HospitalMap, floor: FloorRaster) -> None:
    pose = Pose2D(2.0, 3.0, 0.0)
    nominal = renderer(hospital, floor, "nominal").render(pose)
    dim = renderer(hospital, floor, "dim").render(pose)
    assert grey(dim).mean() < 0.65 * grey(nominal).mean()
    red_over_blue = [f[:, :, 2].mean() / f[:, :, 0].mean() for f in (nominal, dim)]
    assert red_over_blue[1] > 1.08 * red_over_blue[0]


def test_glare_raises_the_brightest_pixels(hospital: HospitalMap, floor: FloorRaster) -> None:
    pose, mirror = glare_pose(hospital)
    nominal = grey(renderer(hospital, floor, "nominal").render(pose))
    glare_renderer = renderer(hospital, floor, "glare")
    glare = grey(glare_renderer.render(pose))
    assert glare.max() >= 250
    # nominal has faint reflections too; glare floods whole blobs of the sensor
    assert (glare >= 250).sum() > 1000
    assert (nominal >= 250).sum() < 0.02 * (glare >= 250).sum()
    assert np.percentile(glare, 99.5) > np.percentile(nominal, 99.5) + 20
    # the spot sits on the light's mirror point, 0.47 m ahead of the lens
    u, v = np.round(glare_renderer.project_ground_point(pose, mirror[None, :])[0]).astype(int)
    assert glare[v - 8 : v + 9, u - 8 : u + 9].min() >= 245
    assert nominal[v - 8 : v + 9, u - 8 : u + 9].max() < 250


def test_glare_moves_with_the_camera_not_with_the_floor(
    hospital: HospitalMap, floor: FloorRaster
) -> None:
    r = renderer(hospital, floor, "glare")
    pose, _ = glare_pose(hospital)
    near = Pose2D(pose.x_m + 0.1, pose.y_m, 0.0)  # 10 cm further on
    spot = {p: next(s for s in r.glare_spots(p) if abs(s.u_px - 319.5) < 1) for p in (pose, near)}
    ground = {p: r.pixels_to_ground(p, np.array([[s.u_px, s.v_px]]))[0] for p, s in spot.items()}
    # m = c + (L - c) h / (h + H): the spot slides 10 cm * (1 - 0.125) on the floor,
    # so it lags the robot by only 1.25 cm while the floor itself slides back 10 cm
    assert ground[near][0] - ground[pose][0] == pytest.approx(0.0875, abs=1e-6)


def test_lights_differ_and_some_are_off(hospital: HospitalMap) -> None:
    big = parse_map({**hospital.model_dump(), "floor": {"size_m": [60.0, 60.0], "seed": 4}})
    power = light_strengths(big)
    assert len(power) == 20 * 20
    assert 0.02 < (power == 0).mean() < 0.15
    lit = power[power > 0]
    assert lit.min() >= 0.6 and lit.max() <= 1.0 and lit.std() > 0.05
    np.testing.assert_array_equal(power, light_strengths(big))  # seeded, stable


def test_light_pools_and_wall_occlusion_shape_the_illumination(hospital: HospitalMap) -> None:
    assert len(light_positions(hospital)) == 3 * 2
    field = illumination_field(hospital, PRESET_PARAMS["glare"])

    def at(x: float, y: float) -> float:
        return float(field[int((6.0 - y) / 0.05), int(x / 0.05)])

    light = strongest_light(hospital)
    assert at(*light) > 1.15 * at(3.0, 3.0)  # under a light vs between four
    assert at(3.0, 5.8) < 0.95 * at(3.0, 5.0)  # the foot of the wall is darker


def test_harsh_bakes_soft_shadows(hospital: HospitalMap, floor: FloorRaster) -> None:
    nominal = illumination_field(hospital, PRESET_PARAMS["nominal"])
    harsh = illumination_field(hospital, PRESET_PARAMS["harsh"])
    assert nominal.min() > 0.8
    assert harsh.min() < 0.6
    # soft: no step between neighbouring 5 cm cells is sharper than a penumbra allows
    assert np.abs(np.diff(harsh, axis=1)).max() < 0.1
    baked = bake_lighting(floor.image, hospital, PRESET_PARAMS["harsh"])
    assert baked.shape == floor.image.shape and baked.mean() < floor.image.mean()


def test_nominal_and_dim_share_one_baked_floor(hospital: HospitalMap) -> None:
    fresh = FloorRaster.from_map(hospital)
    renderer(hospital, fresh, "nominal")
    builds: list[str] = []

    def builder(preset: str) -> Callable[[], np.ndarray]:
        def build() -> np.ndarray:
            builds.append(preset)
            return fresh.image

        return build

    for preset in ("dim", "glare"):
        fresh.variant(("lighting", PRESET_PARAMS[preset].bake_key), builder(preset))
    assert builds == ["glare"]  # dim found nominal's bake


def test_exposure_and_white_balance_drift_over_time() -> None:
    times = np.linspace(0.0, 240.0, 481)
    harsh = np.array([ColourDrift.seeded(PRESET_PARAMS["harsh"], 5).gains_bgr(t) for t in times])
    nominal = np.array(
        [ColourDrift.seeded(PRESET_PARAMS["nominal"], 5).gains_bgr(t) for t in times]
    )
    assert np.log(harsh[:, 1]).std() > 0.08
    assert np.log(nominal[:, 1]).std() < 0.04
    # white balance: the red/blue ratio wanders too, by several percent under harsh
    assert np.log(harsh[:, 2] / harsh[:, 0]).std() > 0.05
    same = ColourDrift.seeded(PRESET_PARAMS["harsh"], 5).gains_bgr(17.0)
    other = ColourDrift.seeded(PRESET_PARAMS["harsh"], 6).gains_bgr(17.0)
    np.testing.assert_array_equal(same, harsh[34])
    assert np.abs(same - other).max() > 1e-3


@pytest.mark.parametrize(("preset", "sigma"), [("nominal", 2.0), ("harsh", 7.0)])
def test_sensor_noise_has_the_preset_sigma(
    hospital: HospitalMap, floor: FloorRaster, preset: str, sigma: float
) -> None:
    r = renderer(hospital, floor, preset)
    pose = Pose2D(2.0, 4.4, math.pi / 2)
    # a twist far below a pixel of blur changes only the frame's noise window
    a = r.render(pose, t_s=1.0).astype(np.float64)
    b = r.render(pose, t_s=1.0, twist_r=(1e-6, 0.0, 0.0)).astype(np.float64)
    unclipped = (a > 20) & (a < 235) & (b > 20) & (b < 235)
    assert (a - b)[unclipped].std() / math.sqrt(2) == pytest.approx(sigma, rel=0.1)
