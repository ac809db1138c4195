"""Frames in flight: the vision worker, the latency of an observation, and a ride that does
not depend on how fast the worker is."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from follower_kit import drive_standalone, scripted_observation

from protocol.geometry import Pose2D
from protocol.hospital_map import load_map
from protocol.robot import CameraSpec, RobotSpec
from robot_agent.hardware import PixelFrame, PoseReading
from robot_agent.lane_follower import LaneFollower
from robot_agent.perception import PerceptionQueue
from robot_agent.settings import AgentSettings
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from sim.world import World

MAP_PATH = Path(__file__).resolve().parents[2] / "maps" / "test_courses.yaml"
RED = LaneColor.named("red")


class _ThreadRecorder:
    """Sees no lane; notes which thread processed which frame (by its first pixel)."""

    def __init__(self) -> None:
        self.seen: list[tuple[int, str]] = []

    def process(self, image_bgr: np.ndarray, color: LaneColor) -> LaneObservation:
        self.seen.append((int(image_bgr[0, 0, 0]), threading.current_thread().name))
        return scripted_observation(image_bgr, None)


def _frame(seq: int, stamp_s: float) -> PixelFrame:
    return PixelFrame(np.full((2, 2, 3), seq, np.uint8), stamp_s, seq)


def test_an_observation_is_due_its_latency_after_the_stamp_and_comes_from_the_worker() -> None:
    recorder = _ThreadRecorder()
    queue = PerceptionQueue(recorder, period_s=1 / 15, latency_s=0.066)
    assert queue.offer(_frame(1, 0.0), RED)
    assert not queue.offer(_frame(2, 0.02), RED)  # within the period: skipped
    assert queue.due(0.06) == [] and queue.in_flight == 1
    assert queue.offer(_frame(3, 0.066), RED)  # the next frame, at the first one's due time
    done = queue.due(0.066)
    assert [d.frame.seq for d in done] == [1] and queue.in_flight == 1
    assert [d.frame.seq for d in queue.due(0.2)] == [3]
    assert [seq for seq, _ in recorder.seen] == [1, 3]
    assert all(name.startswith("perception") for _, name in recorder.seen), recorder.seen
    queue.close()


def test_without_latency_the_frame_is_processed_in_the_tick_that_reads_it() -> None:
    recorder = _ThreadRecorder()
    queue = PerceptionQueue(recorder, period_s=1 / 30, latency_s=0.0)
    assert queue.offer(_frame(7, 1.0), RED)
    assert [d.frame.seq for d in queue.due(1.0)] == [7]
    assert recorder.seen == [(7, threading.current_thread().name)]


class _SlowPerception:
    """The real pipeline, 15 ms slower per frame than it is: a loaded worker."""

    def __init__(self, camera: CameraSpec) -> None:
        self.inner = LanePerception(camera)

    def process(self, image_bgr: np.ndarray, color: LaneColor) -> LaneObservation:
        time.sleep(0.015)
        return self.inner.process(image_bgr, color)


@pytest.mark.slow
def test_the_drive_is_the_same_however_long_the_worker_takes() -> None:
    camera = World(load_map(MAP_PATH)).spec.camera
    fast, slow = drive_standalone(), drive_standalone(_SlowPerception(camera))
    assert len(fast) == len(slow) > 50
    first_diff = next((i for i, (a, b) in enumerate(zip(fast, slow, strict=True)) if a != b), None)
    assert first_diff is None, f"tick {first_diff}: {fast[first_diff]} != {slow[first_diff]}"


def test_a_frame_taken_for_the_old_colour_is_not_applied_after_a_switch() -> None:
    class Hw:
        t = 0.0

        def now_s(self) -> float:
            return self.t

        def read_camera(self) -> PixelFrame:
            return _frame(0, self.t)

        def read_pose(self) -> PoseReading:
            return PoseReading(Pose2D(0.0, 0.0, 0.0), self.t)

        def read_wheel_speeds(self) -> np.ndarray:
            return np.zeros(4)

        def set_wheel_speeds(self, wheel_radps: np.ndarray) -> None:
            pass

    hw, recorder = Hw(), _ThreadRecorder()
    follower = LaneFollower(
        hw,  # type: ignore[arg-type]
        RobotSpec(),
        RED,
        mode="standalone",
        perception=recorder,
        settings=AgentSettings(perception_latency_s=0.05, camera_rate_hz=10.0),
    )
    follower.tick()  # the frame at 0 s goes to the worker for red
    follower.color = LaneColor.named("green")
    hw.t = 0.1
    follower.tick()  # red's observation is due (and dropped); the frame at 0.1 s is for green
    assert follower.frames_processed == 0 and follower.last_observation is None
    hw.t = 0.16
    follower.tick()
    assert follower.frames_processed == 1 and len(recorder.seen) == 2
