"""What the follower and the mission need of the lane pipeline, wherever it runs.

Two implementations: ``robot_agent.vision.pipeline.LanePerception`` runs Algorithm 1 in
the caller's process; ``ProcessLanePerception`` (``vision_process``) hands the frames
to a child process that builds and runs its own ``LanePerception``.
"""

from __future__ import annotations

from concurrent.futures import Future
from typing import Protocol, runtime_checkable

from robot_agent.hardware import CameraFrame
from robot_agent.vision.bev import UInt8Image
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation


class Perception(Protocol):
    """The lane pipeline: frames in order, each to the followed lane's observation.

    It keeps state from frame to frame (where the lane was), so frames are processed in
    the order they come and never two at once.
    """

    def process(self, image_bgr: UInt8Image, color: LaneColor) -> LaneObservation:
        """One camera frame (H x W x 3 BGR uint8) to the observation of ``color``'s lane."""
        ...

    def reset(self) -> None:
        """Forget the lane position (a new leg, a relocated robot)."""
        ...


@runtime_checkable
class SubmittingPerception(Perception, Protocol):
    """A pipeline running elsewhere: frames are handed over in order and their
    observations come back as futures (``PerceptionQueue`` needs no thread for it)."""

    def submit_frame(self, frame: CameraFrame, color: LaneColor) -> Future[LaneObservation]:
        """Hand ``frame`` over now; the future holds its observation."""
        ...
