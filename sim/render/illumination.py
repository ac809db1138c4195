"""The world-fixed part of the lighting, baked into a copy of the floor raster.

The camera sees the floor albedo (``sim.floor``) times an illumination field E,
plus view-dependent glare and camera effects (``sim.render.effects``). E
depends only on the building and the preset, so it is baked once per preset
into a copy of the raster (``bake_lighting``; ``CameraRenderer`` caches it on
the raster by ``LightingParams.bake_key``):

    E(x, y) = (1 - g/2 + g P(x, y)) (1 - o exp(-d_wall / 0.25 m)) (1 - S(x, y))

with P in [0, 1] the Gaussian light pools under the ceiling lights
(``floor.lights`` grid, sigma ``POOL_SIGMA_M``, each light with its own seeded
strength, a few off), g the pool gain, d_wall the distance to the nearest
wall, o the occlusion of the ceiling by walls and S the soft shadows of carts,
beds and people (seeded, harsh preset only). E is built at 5 cm per pixel
(penumbrae are wider than that) and upsampled.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import HospitalMap
from sim.lighting import LightingParams, light_positions, light_strengths
from sim.render.arrays import f32, u8
from sim.render.seeding import rng_for

POOL_SIGMA_M = 0.9  # [m] spread of the diffuse light pool under one light
WALL_OCCLUSION_M = 0.25  # [m] decay length of the darkening next to walls
FIELD_M_PER_PX = 0.05  # [m] resolution of the baked illumination field
FIELD_SCALE = 128.0  # illumination 1.0 <-> 128 in the uint8 multiplier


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
