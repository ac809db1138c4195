"""Where and when the lane pipeline runs: the front end between the camera and the follower.

- ``interface``: ``Perception``, what the follower and the mission need of the pipeline;
- ``queue``: frames in flight, each observation applied at its stamp + the latency;
- ``vision_process``: the pipeline in a child process (``lane_perception`` picks);
- ``frame_source``: frames the child may fetch itself instead of receiving the pixels;
- ``worker_process``: the child-process plumbing (requests in order, shared frame slots).
"""

from __future__ import annotations

from robot_agent.perception.frame_source import FrameRef, FrameSource, SourcedFrame
from robot_agent.perception.interface import Perception, SubmittingPerception
from robot_agent.perception.queue import PerceivedFrame, PerceptionQueue
from robot_agent.perception.vision_process import ProcessLanePerception, lane_perception

__all__ = [
    "FrameRef",
    "FrameSource",
    "PerceivedFrame",
    "Perception",
    "PerceptionQueue",
    "ProcessLanePerception",
    "SourcedFrame",
    "SubmittingPerception",
    "lane_perception",
]
