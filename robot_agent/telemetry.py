"""Dashboard extras at about 1 Hz: held waypoints, the virtual arc of a corner being
taken, the rectified camera view, the lane mask.

Best effort and never needed to run a ride (``protocol.agent_link.Telemetry``):
built from what the active lane follower already holds, encoded small enough
for the link's thumbnail bound. The follower steers in the pose sensor's drifting
frame O; the dashboard draws on the map, so points go out in G (``g_T_o``, the
localisation's fiducial correction, Eq. 1).
"""

from __future__ import annotations

import base64

import cv2
import numpy as np

from protocol.agent_link import MAX_THUMBNAIL_BYTES, MAX_WAYPOINTS, Telemetry
from protocol.geometry import Pose2D
from robot_agent.lane_follower import LaneFollower

THUMB_WIDTH_PX = 160  # the dashboard shows thumbnails about this wide
JPEG_QUALITY = 70


def build_telemetry(
    robot_id: str, follower: LaneFollower | None, *, g_T_o: Pose2D | None = None
) -> Telemetry:
    """What the robot is following now; empty when it is not following a lane.
    ``g_T_o`` takes the follower's points from the pose sensor's frame to the map's."""
    if follower is None:
        return Telemetry(robot_id=robot_id)
    to_map = g_T_o.apply if g_T_o is not None else np.asarray
    held = _polyline(to_map(follower.tracker.waypoints_g))
    arc = follower.virtual_arc_g
    if arc is not None:
        arc = to_map(arc)
    obs = follower.last_observation
    camera = mask = None
    if obs is not None:
        camera = _encode(obs.bev_bgr, ".jpg", [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        mask = _encode(obs.mask, ".png", [])
    return Telemetry(
        robot_id=robot_id,
        waypoints=held,
        virtual_arc=_polyline(arc) if arc is not None else [],
        camera_jpeg_b64=camera,
        lane_mask_png_b64=mask,
    )


def _polyline(points: np.ndarray) -> list[tuple[float, float]]:
    """At most ``MAX_WAYPOINTS`` points, evenly picked, in millimetres' precision."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) > MAX_WAYPOINTS:
        pts = pts[np.linspace(0, len(pts) - 1, MAX_WAYPOINTS).round().astype(int)]
    return [(round(float(x), 3), round(float(y), 3)) for x, y in pts]


def _encode(image: np.ndarray, ext: str, params: list[int]) -> str | None:
    """A thumbnail (the BEV is drawn forward-up); None if it will not fit the bound."""
    if image.size == 0:
        return None
    view = np.ascontiguousarray(image)
    scale = THUMB_WIDTH_PX / view.shape[1]
    size = (THUMB_WIDTH_PX, max(1, round(view.shape[0] * scale)))
    small = cv2.resize(view, size, interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(ext, small, params)
    if not ok or len(data) > MAX_THUMBNAIL_BYTES:
        return None
    return base64.b64encode(data.tobytes()).decode("ascii")
