"""Shared pieces of the lane-follower tests: scripted vision observations, a standalone
drive along the test courses' straight tape."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from protocol.geometry import FloatArray, Pose2D
from protocol.hospital_map import load_map
from robot_agent.lane_follower import LaneFollower, StopAfterDistance
from robot_agent.perception import Perception
from robot_agent.settings import AgentSettings
from robot_agent.vision.lane_mask import calibrate
from robot_agent.vision.pipeline import LaneObservation, StageTimings
from robot_agent.vision.settings import VisionSettings
from sim.hardware import SimHardware
from sim.world import World

COURSES = Path(__file__).resolve().parents[2] / "maps" / "test_courses.yaml"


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


def drive_standalone(perception: Perception | None = None) -> list[tuple[float, ...]]:
    """Follow the straight red tape 0.8 m standalone (control 50 Hz, camera 30 Hz) with
    ``perception`` (None: the follower's own pipeline); every tick's time, wheel
    command and true pose."""
    hospital = load_map(COURSES)
    rgb = {lane.color: lane.rgb for lane in hospital.lanes}
    colours = calibrate(rgb, max_margin=VisionSettings().hue_margin)  # type: ignore[arg-type]
    world = World(hospital, seed=4)
    world.add_robot("r1", Pose2D(6.0, 3.02, 0.03))
    settings = AgentSettings(control_rate_hz=50.0, camera_rate_hz=30.0)
    follower = LaneFollower(
        SimHardware(world, "r1"),
        world.spec,
        colours[hospital.lane("straight-red").color],
        mode="standalone",
        settings=settings,
        perception=perception,
        stop=StopAfterDistance(0.8),
    )
    ticks: list[tuple[float, ...]] = []
    while world.t_s < 10.0 and not follower.done:
        step = follower.tick()
        pose = world.truth.robot_pose("r1")
        ticks.append((step.t_s, *step.tracker.wheel_radps.tolist(), pose.x_m, pose.y_m))
        world.run(settings.control_dt_s)
    assert follower.status == "stopped" and follower.frames_processed > 20
    return ticks
