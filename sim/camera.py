"""The D435i RGB camera C1 of the simulator: floor raster -> 640x480 BGR frame.

One warp per frame. The pixel -> floor relation is a product of fixed and
per-frame 3x3 matrices (``sim.render.ground``):

    raster px = S  G_T_R(pose)  H_img->R  [u, v, 1]^T

H_img->R (intrinsics and mount) is precomputed, G_T_R is the robot pose (paper
Eq. 4), S the raster's metres -> pixels scale (``sim.floor``). Their product is
handed to ``cv2.warpPerspective`` with ``WARP_INVERSE_MAP`` (it maps output
pixels to source pixels), bilinear. We chose this over ``cv2.remap`` with
precomputed maps because the maps would change with every pose: recomputing
them costs more than warpPerspective's own vectorised per-row projection, and
the homography is exact (no map quantisation beyond OpenCV's 1/32 px).
``sim.render.floor_warp`` warps only the raster window in view, and applies the
exposure and white-balance gains to that window (tens of thousands of pixels,
not the frame's 307 200) unless they would clip there.

After the warp and gains, in order: specular glare (added light, scaled by the
exposure gain and saturating, as a reflection that floods the sensor does), the
bodies standing on the floor (robots, chairs, people, beds: ``sim.render.solids``),
motion blur (the exposure integrates the glare too), sensor noise. World-fixed
lighting (light pools, wall occlusion, shadows) is already baked into the floor
variant the warp reads.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import CameraSpec
from sim.floor import FloorRaster, cached_floor
from sim.lighting import LightingPreset, light_positions, light_strengths, lighting_params
from sim.render.effects import (
    BlurBands,
    ColourDrift,
    NoiseBank,
    blur_vectors,
    frame_key,
    motion_blur,
)
from sim.render.floor_warp import FloorWarp
from sim.render.glare import GlareSpot, SpecularGlare
from sim.render.ground import GroundGeometry
from sim.render.illumination import bake_lighting
from sim.render.solids import SolidView, draw_solids

OUTSIDE_FLOOR_BGR = (38, 40, 42)  # what the camera sees past the raster's edge


class CameraRenderer:
    """Renders what camera C1 sees from a true robot pose, with seeded disturbances.

    ``render`` is a pure function of (seed, t_s, pose, twist): the same inputs
    give byte-identical frames.
    """

    def __init__(
        self,
        hospital: HospitalMap,
        camera: CameraSpec,
        *,
        lighting: LightingPreset = "nominal",
        seed: int = 0,
        floor: FloorRaster | None = None,
    ) -> None:
        self.params = lighting_params(lighting)
        self.lighting = lighting
        self.seed = seed
        self.camera = camera
        self.geometry = GroundGeometry.from_camera(camera)
        self.floor = floor if floor is not None else cached_floor(hospital)
        self._source = self.floor.variant(
            ("lighting", self.params.bake_key),
            lambda: bake_lighting(self.floor.image, hospital, self.params),
        )
        self._s_img = self.floor.world_to_px_matrix()
        self._warp = FloorWarp(self._source, (camera.width_px, camera.height_px), OUTSIDE_FLOOR_BGR)
        self._glare = SpecularGlare(
            light_positions(hospital),
            self.geometry,
            self.params,
            strengths=light_strengths(hospital),
        )
        self._noise = NoiseBank((camera.height_px, camera.width_px), self.params.noise_sigma, seed)
        self._drift = ColourDrift.seeded(self.params, seed)
        self._blur_bands = BlurBands.of(self.geometry)

    def image_to_raster(self, robot_pose: Pose2D) -> NDArray[np.float64]:
        """The 3x3 M = S G_T_R H_img->R taking frame pixels to raster pixels."""
        return self._s_img @ robot_pose.matrix() @ self.geometry.img_to_r

    def render(
        self,
        robot_pose: Pose2D,
        *,
        t_s: float = 0.0,
        twist_r: tuple[float, float, float] = (0.0, 0.0, 0.0),
        solids: Sequence[SolidView] = (),
    ) -> NDArray[np.uint8]:
        """The BGR frame (height x width x 3) at the true ``robot_pose`` in G.

        ``twist_r`` = (v_x, v_y, w_z) in R (m/s, m/s, rad/s) sets the motion blur;
        ``t_s`` drives the exposure and white-balance drift; ``solids`` stand on the
        floor and hide it (``sim.render.solids``).
        """
        gains = self._drift.gains_bgr(t_s)
        frame = self._warp.render(self.image_to_raster(robot_pose), gains)
        # glare after the gains, so a reflection that floods the sensor stays 255
        self._glare.apply(frame, robot_pose, gain=float(gains.mean()))
        draw_solids(frame, self.geometry, robot_pose, solids)
        streaks = blur_vectors(
            self.geometry, twist_r, self.params.exposure_s, bands=self._blur_bands
        )
        frame = motion_blur(frame, streaks)
        self._noise.apply(frame, frame_key(self.seed, t_s, robot_pose, twist_r))
        return frame

    def glare_spots(self, robot_pose: Pose2D) -> list[GlareSpot]:
        """The ceiling-light reflections in the frame at ``robot_pose`` (ground truth)."""
        return self._glare.spots(robot_pose)

    def project_ground_point(self, robot_pose: Pose2D, xy_m: NDArray) -> NDArray[np.float64]:
        """(N, 2) floor points in G -> (N, 2) pixels (u, v); NaN if not in the frame."""
        xy_r = robot_pose.inverse().apply(np.asarray(xy_m, np.float64).reshape(-1, 2))
        return self.geometry.ground_to_pixels(xy_r)

    def pixels_to_ground(self, robot_pose: Pose2D, uv_px: NDArray) -> NDArray[np.float64]:
        """(N, 2) pixels -> (N, 2) floor points in G (every pixel sees the floor)."""
        return robot_pose.apply(self.geometry.pixels_to_ground(uv_px))
