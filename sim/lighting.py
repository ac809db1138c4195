"""Lighting presets and the ceiling lights: what the camera's world is lit by.

``LightingPreset`` names a set of numbers (``LightingParams``): world-fixed
effects (light pools, wall occlusion, shadows) that ``sim.render.illumination``
bakes into a copy of the floor raster, and per-frame effects (exposure and
white-balance drift, glare strength, noise, shutter time) that
``sim.render.effects`` applies to each frame. The colour casts (exposure and
white balance) are ``protocol.lighting``'s, which the map check reads too. This
module imports no OpenCV, so the simulator can name presets without loading the
renderer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import HospitalMap
from protocol.lighting import LIGHTING_CASTS, LIGHTING_PRESETS, LightingPreset
from sim.render.seeding import rng_for

__all__ = [
    "CEILING_HEIGHT_M",
    "LIGHTING_PRESETS",
    "LIGHT_OFF_FRACTION",
    "LIGHT_PANEL_RADIUS_M",
    "PRESET_PARAMS",
    "LightingParams",
    "LightingPreset",
    "light_positions",
    "light_strengths",
    "lighting_params",
]

CEILING_HEIGHT_M = 2.8  # [m] height of the ceiling light panels (not in the map format)
LIGHT_PANEL_RADIUS_M = 0.3  # [m] half-size of a 60 cm ceiling panel
LIGHT_OFF_FRACTION = 0.08  # share of ceiling lights that are switched off or broken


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


def _preset(name: str, **rest: float) -> LightingParams:
    """A preset's numbers: its colour cast from ``protocol.lighting`` (which the map
    check reads too), the rest of its effects given here."""
    c = LIGHTING_CASTS[name]
    return LightingParams(
        exposure_gain=c.exposure_gain,
        exposure_drift=c.exposure_drift,
        wb_bgr=c.wb_bgr,
        wb_drift=c.wb_drift,
        **rest,
    )


# fmt: off
PRESET_PARAMS: dict[str, LightingParams] = {
    "nominal": _preset(
        "nominal", noise_sigma=2.0, exposure_s=0.010, pool_gain=0.10, wall_occlusion=0.10,
        specular_peak=20.0, shadow_density_per_m2=0.0, shadow_depth=0.0,
    ),
    # a dim ward at night: half the gain, longer shutter, warm (tungsten) cast
    "dim": _preset(
        "dim", noise_sigma=4.5, exposure_s=0.020, pool_gain=0.10, wall_occlusion=0.10,
        specular_peak=15.0, shadow_density_per_m2=0.0, shadow_depth=0.0,
    ),
    "glare": _preset(
        "glare", noise_sigma=2.5, exposure_s=0.010, pool_gain=0.30, wall_occlusion=0.10,
        specular_peak=190.0, shadow_density_per_m2=0.0, shadow_depth=0.0,
    ),
    # strong glare + shadows + noise + white-balance and exposure drift
    "harsh": _preset(
        "harsh", noise_sigma=7.0, exposure_s=0.012, pool_gain=0.35, wall_occlusion=0.30,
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
