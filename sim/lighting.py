"""Lighting presets and the world-fixed part of the lighting (baked into the floor).

The camera sees the floor albedo (``sim.floor``) times an illumination field,
plus view-dependent specular glare, through a camera with drifting exposure
and white balance, sensor noise and motion blur (``sim.render.effects``).

World-fixed effects depend only on the building, so they are baked once per
preset into a copy of the floor raster (``bake_lighting``, cached on the raster
by ``LightingParams.bake_key``): the illumination field

    E(x, y) = (1 - g/2 + g P(x, y)) (1 - o exp(-d_wall / 0.25 m)) (1 - S(x, y))

with P in [0, 1] the sum of Gaussian light pools under the ceiling lights
(``floor.lights`` grid, sigma ``POOL_SIGMA_M``, each light with its own seeded
strength, a few off), g the pool gain, d_wall the
distance to the nearest wall (o: occlusion of the ceiling by walls) and S the
soft shadows of carts, beds and people (seeded, harsh preset only). E is built
at 5 cm per pixel (penumbrae are wider than that) and upsampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import HospitalMap
from sim.render.arrays import f32, u8
from sim.render.seeding import rng_for

LightingPreset = Literal["nominal", "dim", "glare", "harsh"]
LIGHTING_PRESETS: tuple[str, ...] = get_args(LightingPreset)

CEILING_HEIGHT_M = 2.8  # [m] height of the ceiling light panels (not in the map format)
LIGHT_PANEL_RADIUS_M = 0.3  # [m] half-size of a 60 cm ceiling panel
POOL_SIGMA_M = 0.9  # [m] spread of the diffuse light pool under one light
WALL_OCCLUSION_M = 0.25  # [m] decay length of the darkening next to walls
FIELD_M_PER_PX = 0.05  # [m] resolution of the baked illumination field
LIGHT_OFF_FRACTION = 0.08  # share of ceiling lights that are switched off or broken
FIELD_SCALE = 128.0  # illumination 1.0 <-> 128 in the uint8 multiplier


@dataclass(frozen=True)
class LightingParams:
    """One preset's numbers. Gains are linear multipliers of 8-bit pixel values."""

    exposure_gain: float  # mean sensor gain
    exposure_drift: float  # log-amplitude of the slow gain drift
    wb_bgr: tuple[float, float, float]  # static white-balance error per channel
    wb_drift: float  # log-amplitude of the slow per-channel drift
    noise_sigma: float  # [8-bit levels] sensor noise standard deviation
    exposure_s: float  # [s] shutter time (motion blur length)
    pool_gain: float  # g: contrast of the light pools under the lights
    wall_occlusion: float  # o: darkening at the foot of a wall
    specular_peak: float  # [8-bit levels] added at a glare spot's centre, normal incidence
    shadow_density_per_m2: float  # soft shadows per square metre of floor
    shadow_depth: float  # darkest shadow as a fraction of the light removed

    @property
    def bake_key(self) -> tuple[float, float, float, float]:
        """The parameters the baked floor depends on (nominal and dim share a bake)."""
        return (self.pool_gain, self.wall_occlusion, self.shadow_density_per_m2, self.shadow_depth)


# fmt: off
PRESET_PARAMS: dict[str, LightingParams] = {
    "nominal": LightingParams(
        exposure_gain=1.0, exposure_drift=0.02, wb_bgr=(1.0, 1.0, 1.0), wb_drift=0.01,
        noise_sigma=2.0, exposure_s=0.010, pool_gain=0.10, wall_occlusion=0.10,
        specular_peak=20.0, shadow_density_per_m2=0.0, shadow_depth=0.0,
    ),
    # a dim ward at night: half the gain, longer shutter, warm (tungsten) cast
    "dim": LightingParams(
        exposure_gain=0.5, exposure_drift=0.04, wb_bgr=(0.90, 1.0, 1.06), wb_drift=0.02,
        noise_sigma=4.5, exposure_s=0.020, pool_gain=0.10, wall_occlusion=0.10,
        specular_peak=15.0, shadow_density_per_m2=0.0, shadow_depth=0.0,
    ),
    "glare": LightingParams(
        exposure_gain=1.0, exposure_drift=0.03, wb_bgr=(1.03, 1.0, 0.98), wb_drift=0.02,
        noise_sigma=2.5, exposure_s=0.010, pool_gain=0.30, wall_occlusion=0.10,
        specular_peak=190.0, shadow_density_per_m2=0.0, shadow_depth=0.0,
    ),
    # strong glare + shadows + noise + white-balance and exposure drift
    "harsh": LightingParams(
        exposure_gain=0.92, exposure_drift=0.12, wb_bgr=(1.08, 1.0, 0.90), wb_drift=0.08,
        noise_sigma=7.0, exposure_s=0.012, pool_gain=0.35, wall_occlusion=0.30,
        specular_peak=230.0, shadow_density_per_m2=0.12, shadow_depth=0.55,
    ),
}
# fmt: on


def lighting_params(preset: str) -> LightingParams:
    """The numbers of ``preset``; an unknown name raises ValueError listing the known ones."""
    if preset not in PRESET_PARAMS:
        raise ValueError(
            f"unknown lighting preset {preset!r} (known: {', '.join(LIGHTING_PRESETS)})"
        )
    return PRESET_PARAMS[preset]


def light_positions(hospital: HospitalMap) -> NDArray[np.float64]:
    """(N, 2) ceiling light centres on the ``floor.lights`` grid inside the floor."""
    spec = hospital.floor
    axes = [
        np.arange(spec.lights.offset_m[i], spec.size_m[i] + 1e-9, spec.lights.spacing_m[i])
        for i in (0, 1)
    ]
    gx, gy = np.meshgrid(*axes, indexing="xy")
    return np.column_stack([gx.ravel(), gy.ravel()])


def light_strengths(hospital: HospitalMap) -> NDArray[np.float64]:
    """Relative output of each light of ``light_positions`` (seeded by ``floor.seed``).

    Fixtures age differently and some are off: U(0.6, 1.0), ``LIGHT_OFF_FRACTION``
    of them 0. The same numbers drive the pools and the glare, so they agree.
    """
    n = len(light_positions(hospital))
    rng = rng_for(hospital.floor.seed, 11)
    strength = rng.uniform(0.6, 1.0, n)
    strength[rng.random(n) < LIGHT_OFF_FRACTION] = 0.0
    return strength


def illumination_field(hospital: HospitalMap, params: LightingParams) -> NDArray[np.float32]:
    """E at ``FIELD_M_PER_PX``, row 0 at y = max (the raster's convention)."""
    spec = hospital.floor
    shape = (math.ceil(spec.size_m[1] / FIELD_M_PER_PX), math.ceil(spec.size_m[0] / FIELD_M_PER_PX))
    pools = _light_pools(hospital, shape)
    field = (1.0 - params.pool_gain / 2 + params.pool_gain * pools).astype(np.float32)
    if params.wall_occlusion > 0 and hospital.walls:
        d_wall_m = _distance_to_walls(hospital, shape)
        field *= 1.0 - params.wall_occlusion * np.exp(-d_wall_m / WALL_OCCLUSION_M)
    if params.shadow_density_per_m2 > 0:
        field *= 1.0 - _shadow_mask(hospital, params, shape)
    return field


def _light_pools(hospital: HospitalMap, shape: tuple[int, int]) -> NDArray[np.float32]:
    """P: each light's strength as an impulse, Gaussian-blurred to POOL_SIGMA_M, max 1."""
    impulses = np.zeros(shape, np.float32)
    size_y = hospital.floor.size_m[1]
    lights = light_positions(hospital)
    cols = np.clip((lights[:, 0] / FIELD_M_PER_PX).astype(int), 0, shape[1] - 1)
    rows = np.clip(((size_y - lights[:, 1]) / FIELD_M_PER_PX).astype(int), 0, shape[0] - 1)
    np.add.at(impulses, (rows, cols), light_strengths(hospital).astype(np.float32))
    pools = f32(cv2.GaussianBlur(impulses, (0, 0), POOL_SIGMA_M / FIELD_M_PER_PX))
    return pools / max(float(pools.max()), 1e-9)


def _field_px(points_m: NDArray, size_y_m: float) -> NDArray[np.int32]:
    """Floor metres -> field pixel coordinates with 4 fractional bits for fillPoly."""
    p = np.asarray(points_m, np.float64)
    px = np.column_stack(
        [p[:, 0] / FIELD_M_PER_PX - 0.5, (size_y_m - p[:, 1]) / FIELD_M_PER_PX - 0.5]
    )
    return np.round(px * 16).astype(np.int32)


def _distance_to_walls(hospital: HospitalMap, shape: tuple[int, int]) -> NDArray[np.float32]:
    walls = np.full(shape, 255, np.uint8)
    for wall in hospital.walls:
        pts = _field_px(np.array(wall.points), hospital.floor.size_m[1])
        thick = max(1, round(wall.thickness_m / FIELD_M_PER_PX))
        cv2.polylines(walls, [pts], False, 0, thick, cv2.LINE_8, 4)
    dist = cv2.distanceTransform(walls, cv2.DIST_L2, 5)
    return dist * np.float32(FIELD_M_PER_PX)


def _shadow_mask(
    hospital: HospitalMap, params: LightingParams, shape: tuple[int, int]
) -> NDArray[np.float32]:
    """Soft shadows of furniture and people: rotated boxes and discs, blurred edges."""
    rng = rng_for(hospital.floor.seed, 10)
    width_m, height_m = hospital.floor.size_m
    mask = np.zeros(shape, np.float32)
    for _ in range(int(rng.poisson(params.shadow_density_per_m2 * width_m * height_m))):
        centre = rng.uniform([0, 0], [width_m, height_m])
        half = rng.uniform(0.15, 0.8, 2)
        yaw = rng.uniform(0, math.pi)
        c, s = math.cos(yaw), math.sin(yaw)
        box = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
        corners = centre + box @ np.array([[c, s], [-s, c]])
        depth = params.shadow_depth * float(rng.uniform(0.5, 1.0))
        cv2.fillPoly(mask, [_field_px(corners, height_m)], depth, cv2.LINE_AA, 4)
    penumbra_px = 0.12 / FIELD_M_PER_PX
    return f32(cv2.GaussianBlur(mask, (0, 0), penumbra_px))


def bake_lighting(
    image: NDArray[np.uint8], hospital: HospitalMap, params: LightingParams
) -> NDArray[np.uint8]:
    """The floor ``image`` under the world-fixed illumination E (a new image)."""
    field = illumination_field(hospital, params)
    rows, cols = image.shape[:2]
    full = cv2.resize(field * FIELD_SCALE, (cols, rows), interpolation=cv2.INTER_LINEAR)
    gain = np.clip(full, 0, 255).astype(np.uint8)
    return u8(cv2.multiply(image, cv2.merge([gain, gain, gain]), scale=1.0 / FIELD_SCALE))
