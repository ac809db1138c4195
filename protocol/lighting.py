"""What the lighting presets do to a tape's colour, and the hue the camera then sees.

Each preset multiplies every 8-bit pixel channel c (in B, G, R order, as the
simulator renders) by

    g_c(t) = g0 wb_c exp(a_e s_0(t) + a_wb s_c(t))

with s_k unit-RMS slow drifts (``sim.render.effects.ColourDrift``). The simulator
builds its presets (``sim.lighting.PRESET_PARAMS``) from ``LIGHTING_CASTS``, so a map
check that reasons about colours (``routing.map_check``) uses the very numbers the
camera is rendered with, without importing the simulator.

The seen hue is taken on the raw cast: the agent's white balance against the floor
would undo a cast it estimates correctly, but it is an estimate (a dark, checkered or
speckled floor gives it less to go on) and can be switched off, so a map is judged
on what reaches the sensor.
"""

from __future__ import annotations

import colorsys
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal, get_args

LightingPreset = Literal["nominal", "dim", "glare", "harsh"]
LIGHTING_PRESETS: tuple[str, ...] = get_args(LightingPreset)
HUE_DRIFT_SIGMAS = 1.0  # drift amplitude, in RMS units of s_k, a colour check allows for

RGB = tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class LightingCast:
    """A preset's colour cast: the g0, a_e, wb_c and a_wb of the module docstring."""

    exposure_gain: float  # g0, mean sensor gain
    exposure_drift: float  # a_e, log-amplitude of the slow gain drift
    wb_bgr: tuple[float, float, float]  # wb_c, static white-balance error per channel
    wb_drift: float  # a_wb, log-amplitude of the slow per-channel drift

    def gains_rgb(
        self, drift_bgr: Sequence[float] = (0.0, 0.0, 0.0), exposure: float = 0.0
    ) -> tuple[float, float, float]:
        """g_c for drifts s_c = ``drift_bgr`` and s_0 = ``exposure``, in R, G, B order."""
        g = [
            self.exposure_gain * w * math.exp(self.exposure_drift * exposure + self.wb_drift * s)
            for w, s in zip(self.wb_bgr, drift_bgr, strict=True)
        ]
        return (g[2], g[1], g[0])


# fmt: off
LIGHTING_CASTS: dict[str, LightingCast] = {
    "nominal": LightingCast(exposure_gain=1.0, exposure_drift=0.02, wb_bgr=(1.0, 1.0, 1.0), wb_drift=0.01),
    # a dim ward at night: half the gain, warm (tungsten) cast
    "dim": LightingCast(exposure_gain=0.5, exposure_drift=0.04, wb_bgr=(0.90, 1.0, 1.06), wb_drift=0.02),
    "glare": LightingCast(exposure_gain=1.0, exposure_drift=0.03, wb_bgr=(1.03, 1.0, 0.98), wb_drift=0.02),
    # white-balance and exposure drift on top of a cool cast
    "harsh": LightingCast(exposure_gain=0.92, exposure_drift=0.12, wb_bgr=(1.08, 1.0, 0.90), wb_drift=0.08),
}
# fmt: on


def hue_deg(rgb: Sequence[float]) -> float:
    """HSV hue in [0, 360) of an sRGB colour given as 0..255 channels (red is 0)."""
    r, g, b = (min(max(float(c), 0.0), 255.0) / 255.0 for c in rgb)
    return colorsys.rgb_to_hsv(r, g, b)[0] * 360.0


def hue_distance_deg(a_deg: float, b_deg: float) -> float:
    """Shortest distance between two hues on the 360 degree circle."""
    d = abs(a_deg - b_deg) % 360.0
    return min(d, 360.0 - d)


def seen_rgb(rgb: Sequence[float], gains_rgb: Sequence[float]) -> tuple[float, float, float]:
    """The colour the sensor records: each channel times its gain, clipped to 0..255."""
    r, g, b = (min(max(c * k, 0.0), 255.0) for c, k in zip(rgb, gains_rgb, strict=True))
    return (r, g, b)


def seen_hues_deg(
    rgb: Sequence[float], cast: LightingCast, *, drift_sigmas: float = HUE_DRIFT_SIGMAS
) -> list[float]:
    """The tape's hue under ``cast`` at every corner of the drift box: s_0 and each s_c
    at +-``drift_sigmas`` (16 corners; the static cast alone when ``drift_sigmas`` is 0)."""
    corners = itertools.product((-drift_sigmas, drift_sigmas), repeat=4)
    return [hue_deg(seen_rgb(rgb, cast.gains_rgb(c[1:], c[0]))) for c in corners]


@dataclass(frozen=True, slots=True)
class HueClearance:
    """How close one tape of a pair (``seen``), as the camera sees it under ``preset``,
    comes to the hue range the agent accepts as the other."""

    clearance_deg: float
    preset: str
    seen: int  # 0: the first tape of the pair is the one seen, 1: the second
    seen_hue_deg: float


@lru_cache(maxsize=256)
def hue_clearance(
    a: RGB, b: RGB, margin_deg: float, drift_sigmas: float = HUE_DRIFT_SIGMAS
) -> HueClearance:
    """How far each tape's seen hue stays outside the range the agent accepts as the other:

        c = min over presets p, drift corners k and both orders of dist(h_B(p, k), h_A) - m

    with m = ``margin_deg``; c <= 0 means the agent can take one tape for the other."""
    nominal = (hue_deg(a), hue_deg(b))
    worst = HueClearance(float("inf"), "nominal", 0, nominal[0])
    for preset, cast in LIGHTING_CASTS.items():
        for seen, rgb in enumerate((a, b)):
            other = nominal[1 - seen]
            for h in seen_hues_deg(rgb, cast, drift_sigmas=drift_sigmas):
                c = hue_distance_deg(h, other) - margin_deg
                if c < worst.clearance_deg:
                    worst = HueClearance(c, preset, seen, h)
    return worst
