"""Shared pieces of the lane-follower tests: scripted vision observations."""

from __future__ import annotations

import numpy as np

from protocol.geometry import FloatArray
from robot_agent.vision.pipeline import LaneObservation, StageTimings


def scripted_observation(image_bgr: np.ndarray, waypoints_c1: FloatArray | None) -> LaneObservation:
    """What the pipeline would return seeing these C1 waypoints (None: no lane)."""
    pts = np.zeros((0, 2)) if waypoints_c1 is None else waypoints_c1
    return LaneObservation(
        waypoints_c1 is not None,
        image_bgr,
        image_bgr[:, :, 0],
        pts,
        pts,
        None,
        (),
        False,
        StageTimings(0, 0, 0, 0, 0, 0),
    )
