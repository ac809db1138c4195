"""Specular glare: reflections of the ceiling lights in the glossy floor.

Each spot is a precomputed Gaussian sprite added to the frame (saturating).
The spots' positions come from one 3x3 projective matrix per frame applied to
all lights at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D
from sim.lighting import CEILING_HEIGHT_M, LIGHT_PANEL_RADIUS_M, LightingParams
from sim.render.ground import GroundGeometry

FLOOR_ROUGHNESS_RAD = 0.04  # [rad] spread of the glossy floor's specular lobe
GLARE_ELONGATION = 2.0  # glare spots on a floor stretch toward the viewer (image v)
FRESNEL_F0 = 0.04  # normal-incidence reflectance of vinyl
FRESNEL_RATIO_MAX = 3.0  # cap on the grazing-angle brightening of glare
SPRITE_SIGMAS_PX = (3.0, 4.5, 6.5, 9.0, 13.0, 18.0, 26.0, 36.0, 50.0)


@dataclass(frozen=True)
class GlareSpot:
    """One reflection of a ceiling light in the frame (centre may be just outside)."""

    u_px: float
    v_px: float
    sigma_px: float  # horizontal spread; the spot is GLARE_ELONGATION times taller
    peak: float  # [8-bit levels] added at the centre, before the exposure gain


class SpecularGlare:
    """Reflections of the ceiling lights in the glossy floor.

    For the optical centre c at height h and a light L at ceiling height H, the
    mirror point on the floor is m = c + (L - c) h / (h + H): the spot moves with
    the camera, as real floor glare does. Its angular radius is
    alpha = sqrt((r_L / D)^2 + sigma_r^2) (panel size r_L at path length D, floor
    roughness sigma_r); its peak scales with Schlick's Fresnel term F(theta) / F0
    and with the share of the lobe the panel fills, (r_L / D)^2 / alpha^2.
    """

    def __init__(
        self,
        lights_xy: NDArray,
        geometry: GroundGeometry,
        params: LightingParams,
        *,
        strengths: NDArray | None = None,
    ) -> None:
        lights = np.asarray(lights_xy, np.float64).reshape(-1, 2)
        power = np.ones(len(lights)) if strengths is None else np.asarray(strengths, np.float64)
        self._lights, self._power = lights[power > 0], power[power > 0]
        self._geometry = geometry
        self._peak = params.specular_peak
        self._sprites = {s: _glare_sprite(s) for s in SPRITE_SIGMAS_PX}
        self._log_sigmas = np.log(np.array(SPRITE_SIGMAS_PX))
        self._focal_px = float(geometry.k[0, 0])
        self._lobe_ref = _lobe_share(CEILING_HEIGHT_M + float(geometry.t_r[2]))
        self._lights_h = np.column_stack([self._lights, np.ones(len(self._lights))])
        self._r_to_px = geometry.r_to_pixels()

    def spots(self, robot_pose: Pose2D) -> list[GlareSpot]:
        """Every glare spot that reaches the image, before the exposure gain."""
        u, v, sigma, peak = self._spot_arrays(robot_pose)
        return [
            GlareSpot(float(u[i]), float(v[i]), float(sigma[i]), float(peak[i]))
            for i in range(len(u))
        ]

    def _spot_arrays(self, robot_pose: Pose2D) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """(u, v, sigma, peak) of every spot that reaches the image (``spots``'s fields)."""
        if self._peak <= 0 or len(self._lights) == 0:
            empty = np.zeros(0)
            return empty, empty, empty, empty
        g = self._geometry
        h, big_h = float(g.t_r[2]), CEILING_HEIGHT_M
        cam = robot_pose.apply(g.t_r[:2])[0]
        uv = self._project_mirrors(robot_pose, cam, h / (h + big_h))
        offset = self._lights - cam
        path_m = np.sqrt((offset**2).sum(axis=1) + (h + big_h) ** 2)
        alpha = np.sqrt((LIGHT_PANEL_RADIUS_M / path_m) ** 2 + FLOOR_ROUGHNESS_RAD**2)
        sigma = self._focal_px * alpha / 2.0
        reach = 3.0 * GLARE_ELONGATION * sigma
        ok = (
            np.isfinite(uv[:, 0])
            & (uv[:, 0] > -reach)
            & (uv[:, 0] < g.width_px + reach)
            & (uv[:, 1] > -reach)
            & (uv[:, 1] < g.height_px + reach)
        )
        cos_t = (h + big_h) / path_m[ok]
        fresnel = FRESNEL_F0 + (1 - FRESNEL_F0) * (1 - cos_t) ** 5
        peak = self._peak * self._power[ok] * np.minimum(fresnel / FRESNEL_F0, FRESNEL_RATIO_MAX)
        peak *= _lobe_share(path_m[ok]) / self._lobe_ref
        return uv[ok, 0], uv[ok, 1], sigma[ok], peak

    def _project_mirrors(self, robot_pose: Pose2D, cam: NDArray, k: float) -> NDArray:
        """(N, 2) pixels of the lights' mirror points m = k L + (1 - k) c; NaN behind.

        m is affine in L, and so are G -> R and the camera's projection before its
        division: one 3x3 P = K R_RC^T [t] G_T_R^-1 [[k, 0, (1-k) c_x], [0, k, (1-k) c_y],
        [0, 0, 1]] per frame, applied to every light.
        """
        mirror = np.array([[k, 0.0, (1 - k) * cam[0]], [0.0, k, (1 - k) * cam[1]], [0, 0, 1]])
        hom = self._lights_h @ (self._r_to_px @ robot_pose.inverse().matrix() @ mirror).T
        uv = np.full((len(hom), 2), np.nan)
        front = hom[:, 2] > 1e-9  # the optical frame's z_C (K's last row is [0, 0, 1])
        uv[front] = hom[front, :2] / hom[front, 2:3]
        return uv

    def apply(self, image: NDArray[np.uint8], robot_pose: Pose2D, *, gain: float = 1.0) -> None:
        """Add the glare spots, times the exposure ``gain``, in place (saturating at 255)."""
        u, v, sigma, peak = self._spot_arrays(robot_pose)
        if len(u) == 0:
            return
        # the sprite size closest to each spot's sigma on a log scale (one argmin for all)
        nearest = np.abs(np.log(sigma)[:, None] - self._log_sigmas[None, :]).argmin(axis=1)
        for i, j in enumerate(nearest.tolist()):
            sprite = self._sprites[SPRITE_SIGMAS_PX[j]]
            _add_sprite(image, sprite, float(u[i]), float(v[i]), float(peak[i]) * gain)


def _lobe_share(path_m: NDArray | float) -> NDArray:
    src = (LIGHT_PANEL_RADIUS_M / np.asarray(path_m)) ** 2
    return src / (src + FLOOR_ROUGHNESS_RAD**2)


def _glare_sprite(sigma_px: float) -> NDArray[np.uint8]:
    """A Gaussian of peak 255, GLARE_ELONGATION times taller than wide, +-3 sigma, 3 channels."""
    hw = math.ceil(3 * sigma_px)
    hh = math.ceil(3 * sigma_px * GLARE_ELONGATION)
    x = np.arange(-hw, hw + 1, dtype=np.float32) / sigma_px
    y = np.arange(-hh, hh + 1, dtype=np.float32) / (sigma_px * GLARE_ELONGATION)
    spot = np.exp(-0.5 * (y[:, None] ** 2 + x[None, :] ** 2))
    spot_u8 = np.round(255.0 * spot).astype(np.uint8)
    return np.ascontiguousarray(np.repeat(spot_u8[:, :, None], 3, axis=2))


def _add_sprite(
    image: NDArray[np.uint8], sprite: NDArray[np.uint8], u: float, v: float, peak: float
) -> None:
    """image += sprite * peak / 255 over their overlap, saturating (one addWeighted)."""
    sh, sw = sprite.shape[:2]
    top, left = round(v) - sh // 2, round(u) - sw // 2
    y0, x0 = max(0, top), max(0, left)
    y1, x1 = min(image.shape[0], top + sh), min(image.shape[1], left + sw)
    if y1 <= y0 or x1 <= x0:
        return
    roi = image[y0:y1, x0:x1]
    patch = sprite[y0 - top : y1 - top, x0 - left : x1 - left]
    cv2.addWeighted(roi, 1.0, patch, peak / 255.0, 0.0, dst=roi)
