"""The lane pipeline in a child process: the same observations and the same drive as in
this process, frames and resets in order, clear errors, nothing left behind."""

from __future__ import annotations

import gc
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np
import pytest
from follower_kit import drive_standalone

from protocol.geometry import Pose2D
from protocol.hospital_map import load_map
from robot_agent.perception import ProcessLanePerception, lane_perception
from robot_agent.vision.lane_mask import LaneColor, calibrate
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from robot_agent.vision.settings import VisionSettings
from sim.world import World

pytestmark = pytest.mark.slow  # a vision child process per test

MAP_PATH = Path(__file__).resolve().parents[2] / "maps" / "test_courses.yaml"


def _red() -> LaneColor:
    hospital = load_map(MAP_PATH)
    rgb = {lane.color: lane.rgb for lane in hospital.lanes}
    colours = calibrate(rgb, max_margin=VisionSettings().hue_margin)  # type: ignore[arg-type]
    return colours[hospital.lane("straight-red").color]


def _frames(count: int) -> list[np.ndarray]:
    """Camera frames along the straight red tape, the robot drifting across it."""
    world = World(load_map(MAP_PATH), seed=2)
    robot = world.add_robot("r1", Pose2D(6.0, 3.0, 0.0))
    renderer = robot.camera.renderer()
    return [
        renderer.render(Pose2D(6.0 + 0.05 * k, 3.0 + 0.01 * k, 0.02 * k), t_s=0.1 * k)
        for k in range(count)
    ]


def _same(a: LaneObservation, b: LaneObservation) -> bool:
    return (
        a.lane_found == b.lane_found
        and np.array_equal(a.waypoints_c1, b.waypoints_c1)
        and np.array_equal(a.mask, b.mask)
        and np.array_equal(a.bev_bgr, b.bev_bgr)
    )


def test_the_child_gives_the_observations_of_the_pipeline_here_with_resets_in_order() -> None:
    red, frames = _red(), _frames(6)
    here = LanePerception(World(load_map(MAP_PATH)).spec.camera)
    child = ProcessLanePerception(here.camera)
    try:
        expected, got = [], []
        for k, frame in enumerate(frames):
            if k == 3:  # a new leg: both forget where the lane was
                here.reset()
                child.reset()
            expected.append(here.process(frame, red))
        futures = []
        for k, frame in enumerate(frames):
            if k == 3:
                child.reset()  # queued behind the frames already handed over
            futures.append(child.submit(frame, red))
        got = [f.result(timeout=60) for f in futures]
    finally:
        child.close()
    assert sum(o.lane_found for o in expected) >= 5
    mismatch = [k for k, (a, b) in enumerate(zip(expected, got, strict=True)) if not _same(a, b)]
    assert mismatch == [], f"frames {mismatch} differ between this process and the child"


def test_the_drive_is_the_same_with_vision_in_a_child_process() -> None:
    camera = World(load_map(MAP_PATH)).spec.camera
    child = lane_perception(camera, separate_process=True)
    assert isinstance(child, ProcessLanePerception)
    try:
        here, there = (
            drive_standalone(lane_perception(camera, separate_process=False)),
            drive_standalone(child),
        )
    finally:
        child.close()
    assert len(here) == len(there) > 50
    first_diff = next((i for i, (a, b) in enumerate(zip(here, there, strict=True)) if a != b), None)
    assert first_diff is None, f"tick {first_diff}: {here[first_diff]} != {there[first_diff]}"


def test_a_frame_the_child_renders_from_its_recipe_is_the_frame_rendered_here() -> None:
    world = World(load_map(MAP_PATH), seed=2)
    feed = world.add_robot("r1", Pose2D(6.0, 3.0, 0.0)).camera
    red, here = _red(), LanePerception(world.spec.camera)
    child = ProcessLanePerception(world.spec.camera)
    try:
        frames, futures = [], []
        for k in range(5):
            feed.shutter(Pose2D(6.0 + 0.05 * k, 3.0 + 0.01 * k, 0.02 * k), (0.3, 0.0, 0.1), 0.1 * k)
            frame = feed.read()
            assert frame is not None and frame.ref() is not None
            if k == 4:
                assert frame.image.shape == (480, 640, 3)  # read here first, as a tag
                # detector would: its pixels are sent, not its recipe
            futures.append(child.submit_frame(frame, red))
            frames.append(frame)
        got = [f.result(timeout=60) for f in futures]
        sent_as_recipe = [f.ref() is not None for f in frames[:4]]
        expected = [here.process(f.image, red) for f in frames]  # renders them here now
    finally:
        child.close()
    assert sent_as_recipe == [True] * 4  # the parent never rendered those four
    assert sum(o.lane_found for o in expected) >= 4
    mismatch = [k for k, (a, b) in enumerate(zip(expected, got, strict=True)) if not _same(a, b)]
    assert mismatch == [], f"frames {mismatch} differ between the recipe and the pixels"


def test_an_unknown_command_fails_its_future_by_name() -> None:
    child = ProcessLanePerception(World(load_map(MAP_PATH)).spec.camera)
    try:
        error = child.worker.command("rewind").exception(timeout=60)
    finally:
        child.close()
    assert isinstance(error, RuntimeError)
    assert "lane-vision failed in its process" in str(error)
    assert "unknown command 'rewind' (known: reset, open)" in str(error)


def test_a_frame_of_the_wrong_size_is_refused_by_name() -> None:
    child = ProcessLanePerception(World(load_map(MAP_PATH)).spec.camera)
    try:
        with pytest.raises(ValueError, match=r"camera frame: shape \(48, 64, 3\), the camera"):
            child.submit(np.zeros((48, 64, 3), np.uint8), _red())
    finally:
        child.close()


def test_closing_stops_the_child_and_frees_the_shared_frames() -> None:
    child = ProcessLanePerception(World(load_map(MAP_PATH)).spec.camera)
    child.wait_ready()
    started_s = child.child_cpu_s()
    assert started_s > 0.0  # the interpreter's start and the pipeline's build
    child.process(_frames(1)[0], _red())
    assert child.child_cpu_s() >= started_s
    name = child.worker.shared_memory_name
    process = child.worker.process
    child.close()
    assert not process.is_alive() and process.exitcode == 0  # it ended on "stop"
    with pytest.raises(FileNotFoundError):
        shared_memory.SharedMemory(name=name)


def test_dropping_the_pipeline_ends_its_child() -> None:
    child = ProcessLanePerception(World(load_map(MAP_PATH)).spec.camera)
    process = child.worker.process
    assert process.is_alive()
    del child
    gc.collect()
    process.join(10.0)
    assert not process.is_alive()


def test_a_child_that_died_refuses_new_frames_by_name_and_closes_quietly() -> None:
    child = ProcessLanePerception(World(load_map(MAP_PATH)).spec.camera)
    try:
        child.wait_ready()
        frame = _frames(1)[0]
        child.worker.process.kill()
        child.worker.process.join(10.0)
        with pytest.raises(
            RuntimeError, match=r"the lane-vision process has ended \(exit code -9\)"
        ):
            child.submit(frame, _red())
    finally:
        child.close()
