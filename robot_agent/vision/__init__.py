"""Lane-tracing vision of the paper's Algorithm 1: camera frame -> waypoints in C1 -> G.

Public API::

    perception = LanePerception(camera, VisionSettings(), quantizer="fast")
    obs = perception.process(image_bgr, LaneColor.named("red"), branch="straight")
    latch = CornerLatch()
    out = latch.update(obs, g_T_c1(pose_reading.g_T_c2, c2_T_c1(robot)))
    # out.waypoints_g: a new waypoint set in G, or None (keep following the current one)
"""

from __future__ import annotations

from robot_agent.vision.bev import BevGrid, BevTransform
from robot_agent.vision.centreline import Branch, Junction
from robot_agent.vision.corners import Arc, Corner
from robot_agent.vision.frames import c1_to_global, c2_T_c1, g_T_c1, global_to_c1
from robot_agent.vision.lane_mask import LaneColor, LaneColorError, calibrate
from robot_agent.vision.latch import CornerLatch, LatchOutput, LatchState
from robot_agent.vision.pipeline import LaneObservation, LanePerception, StageTimings
from robot_agent.vision.settings import VisionSettings

__all__ = [
    "Arc",
    "BevGrid",
    "BevTransform",
    "Branch",
    "Corner",
    "CornerLatch",
    "Junction",
    "LaneColor",
    "LaneColorError",
    "LaneObservation",
    "LanePerception",
    "LatchOutput",
    "LatchState",
    "StageTimings",
    "VisionSettings",
    "c1_to_global",
    "c2_T_c1",
    "calibrate",
    "g_T_c1",
    "global_to_c1",
]
