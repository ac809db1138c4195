"""Finding the map's ArUco floor tags in a camera frame (OpenCV's ``ArucoDetector``).

The agent knows where every tag lies (the map) and roughly where it is, so it
only looks when a tag should be in view, and only in the window of the image
where that tag should appear: the predicted corners, projected through the
calibrated ground homography, padded by ``tag_roi_margin_px``. A detection's
four corners go back to the floor through the same homography and a rigid fit
to the tag's known square gives C1_T_tag (the Kabsch/Procrustes solution in 2D:
the rotation angle is atan2 of the summed cross and dot products of the
centred point pairs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.geometry import FloatArray, Pose2D
from protocol.hospital_map import Fiducial, HospitalMap
from protocol.robot import CameraSpec
from robot_agent.mission.settings import MissionSettings
from robot_agent.vision.bev import image_to_ground, project_ground_points

# ArUco corner order (top-left, top-right, bottom-right, bottom-left of the printed
# marker) in the tag frame, in units of half the tag's side
CORNERS_UNIT = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])
QUIET_ZONE_SCALE = 1.6  # the predicted window covers the white border and some slack


@dataclass(frozen=True, slots=True)
class TagSighting:
    """One decoded tag, measured in the planar camera frame C1."""

    tag_id: int
    c1_T_tag: Pose2D
    distance_m: float  # from C1's origin to the tag centre
    residual_m: float  # RMS of the rigid fit of the four corners


def fit_rigid(model: FloatArray, observed: FloatArray) -> tuple[Pose2D, float]:
    """The SE(2) transform T minimising sum |T(model_i) - observed_i|^2, and the RMS residual."""
    a = np.asarray(model, dtype=np.float64)
    b = np.asarray(observed, dtype=np.float64)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    a0, b0 = a - ca, b - cb
    dot = float(np.sum(a0 * b0))
    cross = float(np.sum(a0[:, 0] * b0[:, 1] - a0[:, 1] * b0[:, 0]))
    yaw = math.atan2(cross, dot)
    c, s = math.cos(yaw), math.sin(yaw)
    t = cb - np.array([c * ca[0] - s * ca[1], s * ca[0] + c * ca[1]])
    pose = Pose2D(float(t[0]), float(t[1]), yaw)
    residual = float(np.sqrt(np.mean(np.sum((pose.apply(a) - b) ** 2, axis=1))))
    return pose, residual


def view_polygon(camera: CameraSpec) -> FloatArray:
    """The floor seen by the whole image, in C1 (a convex quadrilateral, counter-clockwise)."""
    w, h = camera.width_px - 1, camera.height_px - 1
    corners = np.array([[0.0, h], [w, h], [w, 0.0], [0.0, 0.0]])  # near-left ... far-left
    poly = image_to_ground(camera, corners)
    if not np.all(np.isfinite(poly)):
        raise ValueError("the camera's top image edge sees above the horizon")
    return poly[::-1] if _signed_area(poly) < 0 else poly


def _signed_area(poly: FloatArray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


class FiducialDetector:
    """ArUco detection of the map's tags, only where and when the map says one is."""

    def __init__(
        self, hospital: HospitalMap, camera: CameraSpec, settings: MissionSettings
    ) -> None:
        self.camera = camera
        self._s = settings
        self._tags = list(hospital.fiducials)
        self._by_id = {f.id: f for f in self._tags}
        self._xy = np.array([[f.x, f.y] for f in self._tags]).reshape(-1, 2)
        self._view = view_polygon(camera)
        self._reach_m = float(np.max(np.linalg.norm(self._view, axis=1)))
        self._view_a = self._view
        self._view_edge = np.roll(self._view, -1, axis=0) - self._view
        self._view_edge_m = np.linalg.norm(self._view_edge, axis=1)
        # how deep inside the view a tag's centre must be for its whole square to be
        self._margin_m = np.array(
            [t.size_m / math.sqrt(2.0) + settings.tag_view_margin_m for t in self._tags]
        )
        dictionary = cv2.aruco.getPredefinedDictionary(
            getattr(cv2.aruco, hospital.fiducial_dictionary)
        )
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)

    def expected(self, g_T_c1: Pose2D) -> list[Fiducial]:
        """Tags whose whole square lies inside the view, by the estimate ``g_T_c1``."""
        if not self._tags:
            return []
        near = np.hypot(*(self._xy - np.array([g_T_c1.x_m, g_T_c1.y_m])).T) <= self._reach_m + 0.5
        if not np.any(near):
            return []
        # each near tag's signed distance to the nearest edge of the (CCW, convex) view,
        # inside > 0: min over the edges a -> b of ((b - a) x (p - a)) / |b - a|
        rel = g_T_c1.inverse().apply(self._xy[near])[:, None, :] - self._view_a
        edge = self._view_edge
        cross = edge[:, 0] * rel[:, :, 1] - edge[:, 1] * rel[:, :, 0]
        depth: list[float] = (cross / self._view_edge_m).min(axis=1).tolist()
        margin: list[float] = self._margin_m[near].tolist()
        near_tags = (t for t, n in zip(self._tags, near.tolist(), strict=True) if n)
        return [t for t, d, m in zip(near_tags, depth, margin, strict=True) if d >= m]

    def detect(
        self,
        image_bgr: NDArray[np.uint8],
        g_T_c1: Pose2D,
        expected: list[Fiducial],
        *,
        uncertainty_m: float = 0.0,
    ) -> list[TagSighting]:
        """Decode the tags in the window around the expected ones; map tags only.

        The window grows with the estimate's uncertainty (3 sigma on the floor), so a
        drifted estimate still finds the tag that will correct it.
        """
        window = self._window(g_T_c1, expected, 3.0 * uncertainty_m)
        if window is None:
            return []
        return self._detect_in(image_bgr, window)

    def detect_anywhere(self, image_bgr: NDArray[np.uint8]) -> list[TagSighting]:
        """Every map tag in the whole frame (a lost estimate cannot predict where)."""
        return self._detect_in(image_bgr, (0, 0, self.camera.width_px, self.camera.height_px))

    def _detect_in(
        self, image_bgr: NDArray[np.uint8], window: tuple[int, int, int, int]
    ) -> list[TagSighting]:
        u0, v0, u1, v1 = window
        grey = cv2.cvtColor(image_bgr[v0:v1, u0:u1], cv2.COLOR_BGR2GRAY)
        corners, ids, _ = self._detector.detectMarkers(grey)
        if ids is None:
            return []
        out = []
        for quad, tag_id in zip(corners, ids.ravel().tolist(), strict=True):
            tag = self._by_id.get(int(tag_id))
            if tag is None:
                continue
            sighting = self._measure(
                tag, np.asarray(quad, dtype=np.float64).reshape(4, 2) + np.array([u0, v0])
            )
            if sighting is not None:
                out.append(sighting)
        return out

    def _window(
        self, g_T_c1: Pose2D, expected: list[Fiducial], slack_m: float
    ) -> tuple[int, int, int, int] | None:
        if not expected:
            return None
        pts = []
        c1_T_g = g_T_c1.inverse()
        for tag in expected:
            half = tag.size_m / 2.0 * QUIET_ZONE_SCALE + slack_m
            square = Pose2D(tag.x, tag.y, tag.yaw_rad).apply(CORNERS_UNIT * half)
            pts.append(project_ground_points(self.camera, c1_T_g.apply(square)))
        uv = np.vstack(pts)
        if not np.all(np.isfinite(uv)):
            uv = uv[np.all(np.isfinite(uv), axis=1)]
            if len(uv) == 0:
                return None
        pad = self._s.tag_roi_margin_px
        u0 = max(0, int(np.floor(uv[:, 0].min())) - pad)
        v0 = max(0, int(np.floor(uv[:, 1].min())) - pad)
        u1 = min(self.camera.width_px, int(np.ceil(uv[:, 0].max())) + pad + 1)
        v1 = min(self.camera.height_px, int(np.ceil(uv[:, 1].max())) + pad + 1)
        return (u0, v0, u1, v1) if u1 - u0 >= 8 and v1 - v0 >= 8 else None

    def _measure(self, tag: Fiducial, corners_px: FloatArray) -> TagSighting | None:
        ground = image_to_ground(self.camera, corners_px)
        if not np.all(np.isfinite(ground)):
            return None
        pose, residual = fit_rigid(CORNERS_UNIT * (tag.size_m / 2.0), ground)
        if residual > self._s.tag_max_residual_m:
            return None  # not the square it claims to be: a misdetection or a damaged tag
        return TagSighting(tag.id, pose, math.hypot(pose.x_m, pose.y_m), residual)
