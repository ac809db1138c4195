"""Synthetic camera frames for the vision tests: a floor plan drawn in C1, seen by the camera.

The plan is a fine raster of the floor in C1 (x forward, y left); it is warped
into the 640x480 image with the calibration homography, so the tests check the
pipeline against geometry they drew themselves, independent of the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.robot import CameraSpec
from robot_agent.vision.bev import ground_to_image_homography

PLAN_M_PER_PX = 0.002  # [m] plan raster, finer than the camera sees anywhere
PLAN_X_M = (0.0, 1.6)  # [m] plan extent ahead of C1
PLAN_Y_M = (-1.0, 1.0)  # [m] plan extent left-right
FLOOR_BGR = (197, 204, 206)


@dataclass
class Plan:
    """A floor drawing in C1 metres; ``render`` gives the camera image of it."""

    camera: CameraSpec = field(default_factory=CameraSpec)
    canvas: NDArray[np.uint8] = field(init=False)

    def __post_init__(self) -> None:
        rows = round((PLAN_X_M[1] - PLAN_X_M[0]) / PLAN_M_PER_PX)
        cols = round((PLAN_Y_M[1] - PLAN_Y_M[0]) / PLAN_M_PER_PX)
        self.canvas = np.full((rows, cols, 3), FLOOR_BGR, np.uint8)

    def to_px(self, points_c1: NDArray[np.float64]) -> NDArray[np.float64]:
        """C1 metres to plan (col, row) with sub-pixel precision."""
        p = np.asarray(points_c1, dtype=np.float64).reshape(-1, 2)
        col = (PLAN_Y_M[1] - p[:, 1]) / PLAN_M_PER_PX - 0.5
        row = (PLAN_X_M[1] - p[:, 0]) / PLAN_M_PER_PX - 0.5
        return np.column_stack([col, row])

    def lane(
        self, points_c1: NDArray[np.float64], bgr: tuple[int, int, int], width_m: float = 0.05
    ) -> Plan:
        """Draw a tape of ``width_m`` along the polyline (anti-aliased, 1/16 px precision)."""
        px = np.rint(self.to_px(points_c1) * 16).astype(np.int32)
        thickness = max(1, round(width_m / PLAN_M_PER_PX))
        cv2.polylines(self.canvas, [px], False, bgr, thickness, cv2.LINE_AA, shift=4)
        return self

    def patch(self, centre_c1: tuple[float, float], radius_m: float, bgr: tuple[int, ...]) -> Plan:
        c = self.to_px(np.array(centre_c1))[0]
        r = round(radius_m / PLAN_M_PER_PX)
        cv2.circle(self.canvas, (round(c[0]), round(c[1])), r, bgr, -1, cv2.LINE_AA)
        return self

    def glare(self, centre_c1: tuple[float, float], radius_m: float, strength: float) -> Plan:
        """A specular spot: blend toward white with a Gaussian falloff."""
        c = self.to_px(np.array(centre_c1))[0]
        rows, cols = self.canvas.shape[:2]
        yy, xx = np.mgrid[0:rows, 0:cols]
        sigma = radius_m / PLAN_M_PER_PX
        w = strength * np.exp(-((xx - c[0]) ** 2 + (yy - c[1]) ** 2) / (2 * sigma**2))
        blended = self.canvas * (1 - w[..., None]) + 255.0 * w[..., None]
        self.canvas = np.clip(blended, 0, 255).astype(np.uint8)
        return self

    def render(self, *, noise: float = 0.0, seed: int = 0) -> NDArray[np.uint8]:
        """The camera image of the plan (BGR uint8, camera resolution)."""
        cam = self.camera
        c1_from_plan = np.array(
            [
                [0.0, -PLAN_M_PER_PX, PLAN_X_M[1] - 0.5 * PLAN_M_PER_PX],
                [-PLAN_M_PER_PX, 0.0, PLAN_Y_M[1] - 0.5 * PLAN_M_PER_PX],
                [0.0, 0.0, 1.0],
            ]
        )
        image_from_plan = ground_to_image_homography(cam) @ c1_from_plan
        img = cv2.warpPerspective(
            self.canvas, image_from_plan, (cam.width_px, cam.height_px), flags=cv2.INTER_AREA
        )
        if noise > 0:
            rng = np.random.default_rng(seed)
            img = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)
        return np.asarray(img, dtype=np.uint8)


def straight(y_m: float = 0.0, yaw_rad: float = 0.0, length_m: float = 1.6) -> np.ndarray:
    """A straight lane from the near floor through (0.25, y) at ``yaw_rad`` off forward."""
    d = np.array([np.cos(yaw_rad), np.sin(yaw_rad)])
    p0 = np.array([0.25, y_m]) - 0.3 * d
    return np.array([p0, p0 + length_m * d])


def arc_lane(radius_m: float, *, left: bool = True, y0_m: float = 0.0) -> np.ndarray:
    """A lane starting straight ahead at (0, y0) and curving with ``radius_m``."""
    s = np.linspace(0.0, 1.8, 400)
    a = s / radius_m
    sign = 1.0 if left else -1.0
    x = radius_m * np.sin(a)
    y = y0_m + sign * radius_m * (1 - np.cos(a))
    keep = a <= np.pi / 2
    return np.column_stack([x[keep], y[keep]])


def corner_lane(x_vertex_m: float, *, left: bool = True, y0_m: float = 0.0) -> np.ndarray:
    """Straight ahead from behind C1 to a sharp 90 degree turn at (x_vertex, y0)."""
    sign = 1.0 if left else -1.0
    return np.array([[-0.2, y0_m], [x_vertex_m, y0_m], [x_vertex_m, y0_m + sign * 1.0]])


def hsv_bgr(h: int, s: int = 220, v: int = 200) -> tuple[int, int, int]:
    """BGR of an OpenCV HSV colour (h 0..179)."""
    px = cv2.cvtColor(np.array([[[h, s, v]]], np.uint8), cv2.COLOR_HSV2BGR)[0, 0]
    return int(px[0]), int(px[1]), int(px[2])
