"""Motion control of the robot agent (paper Sec. 3.2, DESIGN.md; docs/control.md).

One algorithm per module, pure numpy functions; the only state lives in
``LaneTracker`` (tracker.py), ``SpeedPlanner`` and ``PointToPoseController``.
"""

from __future__ import annotations

from robot_agent.control.controllers import make_controller
from robot_agent.control.interface import (
    CONTROLLER_NAMES,
    ChassisCommand,
    Controller,
    ControllerName,
    DriveMode,
    LaneObservation,
    TrackingState,
    TrackingTarget,
)
from robot_agent.control.point_to_pose import PointToPoseController, PoseLimits, PoseStep
from robot_agent.control.tracker import LaneTracker, TrackerOutput, TrackerStatus

__all__ = [
    "CONTROLLER_NAMES",
    "ChassisCommand",
    "Controller",
    "ControllerName",
    "DriveMode",
    "LaneObservation",
    "LaneTracker",
    "PointToPoseController",
    "PoseLimits",
    "PoseStep",
    "TrackerOutput",
    "TrackerStatus",
    "TrackingState",
    "TrackingTarget",
    "make_controller",
]
