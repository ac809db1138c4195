"""Camera frames in flight: frame k's lane pipeline runs on a worker thread while the
control loop drives on, and its observation is applied at ``stamp_k + latency``.

A real robot's vision takes tens of milliseconds, so its result arrives after the
frame's shutter time; the follower already places a frame's waypoints with the pose AT
THE FRAME'S STAMP (``PoseHistory``), so a late result is put where the lane was seen.
Each result is applied at exactly ``stamp + AgentSettings.perception_latency_s`` of the
robot's clock (the first control tick at or after it), and the control loop waits for
the worker only if it is not done by then. So the ride does not depend on how fast the
worker happens to be: the same seed gives the same ride on a quiet machine or a loaded
one, in a simulator stepping as fast as the CPU allows and on a real clock (where the
wait is rare: the pipeline takes a few ms, the default latency is one frame of the
15 Hz stream). Latency 0 processes the frame in the tick that reads it, on the
control thread.

One worker per queue, first in first out: the pipeline keeps state from frame to frame
(where the lane was, the colour-bin table), so frames are processed in order and never
two at once. The worker reads the frame's pixels (``CameraFrame.image``), so whatever
a camera does to hand them out runs on the worker too. OpenCV and numpy release the
GIL in the heavy calls (the BEV warp, masks, contours), so the worker and the control
loop share two cores. A pipeline in a process of its own (``SubmittingPerception``)
needs no worker thread: the frame is handed over in the tick that takes it.
"""

from __future__ import annotations

import math
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

from robot_agent.hardware import CameraFrame
from robot_agent.perception.interface import Perception, SubmittingPerception
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation as VisionObservation

DUE_SLACK_S = 1e-9  # [s] a result due at a tick's very time counts as due


@dataclass(frozen=True, slots=True)
class PerceivedFrame:
    """A frame's observation, now due: ``color`` is the lane colour it was processed for."""

    frame: CameraFrame
    color: LaneColor
    observation: VisionObservation


@dataclass(frozen=True, slots=True)
class _InFlight:
    due_s: float
    frame: CameraFrame
    color: LaneColor
    result: Future[VisionObservation]


class PerceptionQueue:
    """Takes at most one frame per ``period_s`` and hands its observation back
    ``latency_s`` after the frame's stamp."""

    def __init__(self, perception: Perception, *, period_s: float, latency_s: float) -> None:
        self._perception = perception
        self._period_s = period_s
        self._latency_s = latency_s
        self._next_frame_s = -math.inf
        self._in_flight: deque[_InFlight] = deque()
        self._pool: ThreadPoolExecutor | None = None

    @property
    def in_flight(self) -> int:
        """Frames taken whose observation is not handed back yet."""
        return len(self._in_flight)

    def offer(self, frame: CameraFrame | None, color: LaneColor) -> bool:
        """Start processing ``frame`` for ``color`` if a frame is due; True if taken."""
        period = self._period_s
        # a quarter period of slack: stamps quantised to a simulator step may land early
        if frame is None or frame.stamp_s < self._next_frame_s - period / 4:
            return False
        # due times advance by whole periods, so a faster camera is decimated to the rate
        if math.isfinite(self._next_frame_s):
            self._next_frame_s = max(self._next_frame_s + period, frame.stamp_s - period / 2)
        else:
            self._next_frame_s = frame.stamp_s + period
        self._in_flight.append(
            _InFlight(frame.stamp_s + self._latency_s, frame, color, self._start(frame, color))
        )
        return True

    def due(self, now_s: float) -> list[PerceivedFrame]:
        """The observations due by ``now_s``, oldest first (waits for the worker)."""
        done: list[PerceivedFrame] = []
        while self._in_flight and self._in_flight[0].due_s <= now_s + DUE_SLACK_S:
            item = self._in_flight.popleft()
            done.append(PerceivedFrame(item.frame, item.color, item.result.result()))
        return done

    def close(self) -> None:
        """Drop the frames in flight and let the worker thread end."""
        self._in_flight.clear()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def _start(self, frame: CameraFrame, color: LaneColor) -> Future[VisionObservation]:
        if self._latency_s <= 0.0:
            now: Future[VisionObservation] = Future()
            now.set_result(self._process(frame, color))
            return now
        if isinstance(self._perception, SubmittingPerception):
            # handed over here, in order: the other process may fetch the frame itself
            return self._hand_over(self._perception, frame, color)
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="perception")
        return self._pool.submit(self._process, frame, color)

    def _process(self, frame: CameraFrame, color: LaneColor) -> VisionObservation:
        return self._perception.process(frame.image, color)

    @staticmethod
    def _hand_over(
        perception: SubmittingPerception, frame: CameraFrame, color: LaneColor
    ) -> Future[VisionObservation]:
        try:
            return perception.submit_frame(frame, color)
        except Exception as exc:  # a hand-over error reaches due() as the result
            failed: Future[VisionObservation] = Future()
            failed.set_exception(exc)
            return failed
