"""``towfleet bench vision``: the lane-tracing pipeline's speed and its fidelity to the paper's.

Frames are rendered by the simulator's camera along every test course, under
every lighting preset: poses spaced evenly between the course's start and end
stations, with a little cross-track (sd 2 cm) and yaw (sd 3 degrees) error and
a forward twist so motion blur is exercised. Each frame goes through the fast
pipeline and through the reference one (plain ``cv2.kmeans`` over every BEV
pixel, as the paper describes), both single-threaded. Reported:

- ``fps``: 1000 / median wall-clock milliseconds of the fast
  ``LanePerception.process`` (the whole call, BEV warp to waypoints);
  ``reference_fps`` likewise; ``speedup`` = their ratio. ``fps_cpu`` and
  friends use the thread's CPU time instead, which other processes sharing
  the cores do not inflate (the 1-minute load average is reported beside).
- ``mask_iou_vs_reference``: mean over frames of the IoU of the two lane masks
  (frames where both are empty are left out and counted), and per preset its
  mean and minimum.
- ``stage_ms``: median milliseconds of each stage, both pipelines.

Timings are taken over the frames in which the reference pipeline finds a
lane (``timed_frames``); frames of bare floor are counted, not timed.

Rendering is not timed. Progress goes to stderr, the JSON object to stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import cv2
import numpy as np

from cli.errors import CliError
from cli.options import TEST_COURSES, add_json, add_map, add_seed
from protocol.geometry import Pose2D, project_onto_polyline
from protocol.hospital_map import Course, HospitalMap, load_map
from protocol.robot import CameraSpec
from robot_agent.vision.lane_mask import LaneColor, calibrate, mask_iou
from robot_agent.vision.pipeline import LaneObservation, LanePerception
from robot_agent.vision.settings import VisionSettings

if TYPE_CHECKING:
    from sim.lighting import LightingPreset

STAGES = ("bev_ms", "quantize_ms", "mask_ms", "contours_ms", "centreline_ms", "waypoints_ms")
CROSS_TRACK_SD_M = 0.02  # [m] pose scatter about the lane
YAW_SD_RAD = math.radians(3.0)
SPEED_RANGE_MPS = (0.3, 1.0)  # forward speed of a clip: frame spacing and motion blur
CAMERA_RATE_HZ = 15.0  # the agent's camera rate (frames 2-7 cm apart)
CLIP_FRAMES = 10  # consecutive frames per clip


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser, default=TEST_COURSES, what="map with test courses")
    parser.add_argument(
        "--frames",
        type=int,
        default=30,
        metavar="N",
        help="frames per course and lighting preset (default 30)",
    )
    add_seed(parser, what="poses and renderer noise")
    add_json(parser)
    parser.set_defaults(run=run)


@dataclass
class _Tally:
    """Per-frame timings of one pipeline, kept for frames with a lane in view.

    A frame without tape (a pose past a corner looking at bare floor) skips
    tracing and would flatter the figures, so it is counted but not timed.
    """

    total_ms: list[float] = field(default_factory=list)
    cpu_ms: list[float] = field(default_factory=list)
    stages: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    frames: int = 0
    found: int = 0

    def add(self, obs: LaneObservation, total_ms: float, cpu_ms: float, *, timed: bool) -> None:
        self.frames += 1
        self.found += int(obs.lane_found)
        if not timed:
            return
        self.total_ms.append(total_ms)
        self.cpu_ms.append(cpu_ms)
        for stage in STAGES:
            self.stages[stage].append(getattr(obs.timings, stage))

    def summary(self) -> dict[str, Any]:
        t = np.array(self.total_ms)
        return {
            "timed_frames": len(t),
            "median_ms": round(float(np.median(t)), 4),
            "mean_ms": round(float(t.mean()), 4),
            "p95_ms": round(float(np.percentile(t, 95)), 4),
            "cpu_median_ms": round(float(np.median(self.cpu_ms)), 4),
            "cpu_mean_ms": round(float(np.mean(self.cpu_ms)), 4),
            "lane_found_rate": round(self.found / max(1, self.frames), 4),
            "stage_ms": {s: round(statistics.median(v), 4) for s, v in self.stages.items()},
        }


def course_poses(
    hospital: HospitalMap, course: Course, n: int, rng: np.random.Generator
) -> list[tuple[Pose2D, float, float]]:
    """``n`` camera poses (pose, forward speed, time) along the course, as the camera
    would stream them: clips of ``CLIP_FRAMES`` consecutive frames at
    ``CAMERA_RATE_HZ``, the clips spread evenly from the start to the end station."""
    line = hospital.lane(course.lane).centreline
    s0 = project_onto_polyline(line, _xy(hospital, course.start))[1]
    s1 = project_onto_polyline(line, _xy(hospital, course.end))[1]
    seg = np.hypot(*np.diff(line, axis=0).T)
    s_line = np.concatenate([[0.0], np.cumsum(seg)])
    n_clips = math.ceil(n / CLIP_FRAMES)
    out: list[tuple[Pose2D, float, float]] = []
    for clip, s_start in enumerate(np.linspace(s0, s1 - 1.0, n_clips)):
        speed = float(rng.uniform(*SPEED_RANGE_MPS))
        lateral = float(np.clip(rng.normal(0.0, CROSS_TRACK_SD_M), -0.05, 0.05))
        yaw_error = float(rng.normal(0.0, YAW_SD_RAD))
        for i in range(min(CLIP_FRAMES, n - len(out))):
            s = s_start + i * speed / CAMERA_RATE_HZ
            x, y = np.interp(s, s_line, line[:, 0]), np.interp(s, s_line, line[:, 1])
            _, _, heading = project_onto_polyline(line, np.array([x, y]))
            pose = Pose2D(
                float(x) - lateral * math.sin(heading),
                float(y) + lateral * math.cos(heading),
                heading + yaw_error,
            )
            out.append((pose, speed, 10.0 * clip + i / CAMERA_RATE_HZ))
    return out


def _xy(hospital: HospitalMap, station: str) -> np.ndarray:
    pose = hospital.station(station).pose
    return np.array([pose.x, pose.y])


def _timed(
    perception: LanePerception, image: np.ndarray, color: LaneColor
) -> tuple[LaneObservation, float, float]:
    """The observation, wall-clock ms and this thread's CPU ms of one ``process`` call."""
    t0, c0 = time.perf_counter(), time.thread_time()
    obs = perception.process(image, color)
    return obs, 1000.0 * (time.perf_counter() - t0), 1000.0 * (time.thread_time() - c0)


def bench_preset(
    hospital: HospitalMap,
    preset: str,
    colors: dict[str, LaneColor],
    args: argparse.Namespace,
    tallies: tuple[_Tally, _Tally],
) -> list[float]:
    """Run both pipelines on every course under ``preset``; returns the frames' IoUs."""
    # the agent never imports the simulator; this benchmark needs its rendered frames
    from sim.camera import CameraRenderer

    camera = CameraSpec()
    lighting = cast("LightingPreset", preset)
    renderer = CameraRenderer(hospital, camera, lighting=lighting, seed=args.seed)
    rng = np.random.default_rng(args.seed)
    ious: list[float] = []
    for course in hospital.courses:
        color = colors[hospital.lane(course.lane).color]
        settings = VisionSettings(floor_rgb=hospital.floor.tile_rgb)
        fast = LanePerception(camera, settings, quantizer="fast")
        reference = LanePerception(camera, settings, quantizer="reference")
        for pose, speed, t_s in course_poses(hospital, course, args.frames, rng):
            image = renderer.render(pose, t_s=t_s, twist_r=(speed, 0.0, 0.0))
            obs_fast, ms_fast, cpu_fast = _timed(fast, image, color)
            obs_ref, ms_ref, cpu_ref = _timed(reference, image, color)
            in_view = obs_ref.lane_found  # the paper's pipeline sees a lane here
            tallies[0].add(obs_fast, ms_fast, cpu_fast, timed=in_view)
            tallies[1].add(obs_ref, ms_ref, cpu_ref, timed=in_view)
            iou = mask_iou(obs_fast.mask, obs_ref.mask)
            if iou is not None:
                ious.append(iou)
        print(
            f"bench vision: {preset:8s} {course.name:12s} {args.frames} frames, "
            f"fast {statistics.median(tallies[0].total_ms[-args.frames :] or [0.0]):.2f} ms, "
            f"reference {statistics.median(tallies[1].total_ms[-args.frames :] or [0.0]):.1f} ms",
            file=sys.stderr,
        )
    return ious


def _iou_summary(ious: list[float], frames: int) -> dict[str, Any]:
    return {
        "mean": round(float(np.mean(ious)), 4) if ious else None,
        "min": round(float(np.min(ious)), 4) if ious else None,
        "frames": len(ious),
        "frames_both_empty": frames - len(ious),
    }


def run(args: argparse.Namespace) -> int:
    if args.frames < 2:
        raise CliError(f"--frames must be at least 2, got {args.frames}")
    from sim.lighting import LIGHTING_PRESETS  # see bench_preset: the benchmark needs sim

    hospital = load_map(args.map)
    if not hospital.courses:
        raise CliError(f"{args.map}: the map has no test courses (courses: is empty)")
    cv2.setNumThreads(1)
    settings = VisionSettings()
    colors = calibrate(
        {lane.color: lane.rgb for lane in hospital.lanes},
        max_margin=settings.hue_margin,
        s_min=settings.s_min,
        v_min=settings.v_min,
    )
    tallies = (_Tally(), _Tally())
    by_preset: dict[str, Any] = {}
    all_ious: list[float] = []
    for preset in LIGHTING_PRESETS:
        ious = bench_preset(hospital, preset, colors, args, tallies)
        by_preset[preset] = _iou_summary(ious, args.frames * len(hospital.courses))
        all_ious += ious
    result = _result(args, hospital, settings, tallies, by_preset, all_ious)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def _result(
    args: argparse.Namespace,
    hospital: HospitalMap,
    settings: VisionSettings,
    tallies: tuple[_Tally, _Tally],
    by_preset: dict[str, Any],
    ious: list[float],
) -> dict[str, Any]:
    fast, ref = tallies[0].summary(), tallies[1].summary()
    grid = settings.grid()
    return {
        "map": str(args.map),
        "courses": [c.name for c in hospital.courses],
        "presets": list(by_preset),
        "frames": tallies[0].frames,
        "threads": 1,
        "bev_px": [grid.rows, grid.cols],
        "bev_resolution_m": grid.resolution_m,
        "kmeans_k": settings.kmeans_k,
        "fps": round(1000.0 / fast["median_ms"], 1),
        "reference_fps": round(1000.0 / ref["median_ms"], 2),
        "speedup": round(ref["median_ms"] / fast["median_ms"], 2),
        # the same from the thread's CPU time: what one core costs on a shared machine
        "fps_cpu": round(1000.0 / fast["cpu_median_ms"], 1),
        "reference_fps_cpu": round(1000.0 / ref["cpu_median_ms"], 2),
        "speedup_cpu": round(ref["cpu_median_ms"] / fast["cpu_median_ms"], 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "mask_iou_vs_reference": round(float(np.mean(ious)), 4) if ious else None,
        "mask_iou_by_preset": by_preset,
        "fast": fast,
        "reference": ref,
        "stage_ms": fast["stage_ms"],
    }
