"""``towfleet bench render``: milliseconds per 640x480 camera frame, as JSON.

Frames are rendered at poses a lane-following robot would have: a random point
of a random lane (weighted by length), heading along the lane with a little
cross-track and yaw error, and a moving twist (0.2-1.0 m/s forward, a little
sideways, turning up to ~0.6 rad/s), so motion blur is exercised as in use.
Every preset renders the same poses. The floor raster is built once; each
preset's lighting bake is timed separately and excluded from the frame times.

``render_ms_*`` are wall-clock times; on a machine shared with other work they
include time the core was taken away, so ``render_cpu_ms_*`` (the rendering
thread's CPU time) and the 1-minute load average before and after are
reported beside them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import cast

import cv2
import numpy as np

from cli.errors import CliError
from cli.options import add_json, add_map, add_seed
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import CameraSpec
from sim.camera import CameraRenderer
from sim.floor import FloorRaster
from sim.lighting import LIGHTING_PRESETS, LightingPreset
from sim.render.effects import blur_vectors

WARMUP_FRAMES = 10

Samples = list[tuple[Pose2D, tuple[float, float, float]]]  # (pose in G, twist in R)


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser)
    parser.add_argument(
        "--frames",
        type=int,
        default=300,
        metavar="N",
        help="timed frames per lighting preset (default 300)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        metavar="N",
        help="OpenCV threads, cv2.setNumThreads (default 1)",
    )
    add_seed(parser)
    add_json(parser)
    parser.set_defaults(run=run_bench_render)


def sample_poses(hospital: HospitalMap, n: int, seed: int) -> Samples:
    """``n`` (pose, twist) pairs of a robot following the map's lanes."""
    rng = np.random.default_rng(seed)
    lengths = np.array([lane.length_m for lane in hospital.lanes])
    out = []
    for lane_i in rng.choice(len(lengths), n, p=lengths / lengths.sum()):
        line = hospital.lanes[lane_i].centreline
        i = int(rng.integers(0, len(line) - 1))
        d = line[i + 1] - line[i]
        heading = math.atan2(d[1], d[0])
        normal = np.array([-math.sin(heading), math.cos(heading)])
        xy = line[i] + normal * rng.normal(0.0, 0.03)
        pose = Pose2D(float(xy[0]), float(xy[1]), heading + float(rng.normal(0.0, 0.05)))
        twist = (
            float(rng.uniform(0.2, 1.0)),
            float(rng.normal(0.0, 0.05)),
            float(rng.normal(0.0, 0.3)),
        )
        out.append((pose, twist))
    return out


def _percentile_ms(times_ns: list[int], q: float) -> float:
    return round(float(np.percentile(np.array(times_ns) / 1e6, q)), 3)


def _time_preset(renderer: CameraRenderer, samples: Samples) -> tuple[list[int], list[int]]:
    """Wall-clock and thread-CPU nanoseconds per frame.

    With one OpenCV thread all the work runs on the calling thread, so its CPU
    time is the frame's cost without the time other processes held the core.
    """
    for pose, twist in samples[:WARMUP_FRAMES]:
        renderer.render(pose, twist_r=twist)
    wall, cpu = [], []
    for k, (pose, twist) in enumerate(samples):
        start, start_cpu = time.perf_counter_ns(), time.thread_time_ns()
        renderer.render(pose, t_s=k / 30.0, twist_r=twist)
        cpu.append(time.thread_time_ns() - start_cpu)
        wall.append(time.perf_counter_ns() - start)
    return wall, cpu


def _bench_preset(
    hospital: HospitalMap, floor: FloorRaster, preset: str, samples: Samples, seed: int
) -> tuple[list[int], list[int], dict[str, float]]:
    """Frame times (ns, wall and CPU) of one preset and its summary."""
    start = time.perf_counter()
    lighting = cast(LightingPreset, preset)
    renderer = CameraRenderer(hospital, CameraSpec(), lighting=lighting, seed=seed, floor=floor)
    setup_s = time.perf_counter() - start
    wall, cpu = _time_preset(renderer, samples)
    exposure_s = renderer.params.exposure_s
    blurred = sum(
        any(
            math.hypot(du, dv) >= 1
            for *_, du, dv in blur_vectors(renderer.geometry, tw, exposure_s)
        )
        for _, tw in samples
    )
    return (
        wall,
        cpu,
        {
            "p50": _percentile_ms(wall, 50),
            "p90": _percentile_ms(wall, 90),
            "cpu_p50": _percentile_ms(cpu, 50),
            "setup_s": round(setup_s, 3),
            "blurred_fraction": round(blurred / len(samples), 3),
        },
    )


def run_bench_render(args: argparse.Namespace) -> int:
    if args.frames < 1:
        raise CliError(f"--frames: must be at least 1, got {args.frames}")
    if args.threads < 0:
        raise CliError(f"--threads: must be 0 or more, got {args.threads}")
    hospital = load_map(args.map)
    cv2.setNumThreads(args.threads)
    print(f"bench render: building the floor of {hospital.name!r} ...", file=sys.stderr)
    floor = FloorRaster.from_map(hospital)
    samples = sample_poses(hospital, args.frames, args.seed)
    all_times: list[int] = []
    all_cpu: list[int] = []
    per_preset: dict[str, dict[str, float]] = {}
    load_before = os.getloadavg()[0]
    for i, preset in enumerate(LIGHTING_PRESETS, start=1):
        wall, cpu, per_preset[preset] = _bench_preset(hospital, floor, preset, samples, args.seed)
        all_times += wall
        all_cpu += cpu
        print(
            f"bench render: {preset} ({i}/{len(LIGHTING_PRESETS)}) {args.frames} frames, "
            f"p50 {per_preset[preset]['p50']} ms",
            file=sys.stderr,
        )
    camera = CameraSpec()
    result = {
        "bench": "render",
        "map": hospital.name,
        "frame_px": [camera.width_px, camera.height_px],
        "frames": len(all_times),
        "render_ms_p50": _percentile_ms(all_times, 50),
        "render_ms_p90": _percentile_ms(all_times, 90),
        "render_ms_mean": round(float(np.mean(all_times)) / 1e6, 3),
        "render_cpu_ms_p50": _percentile_ms(all_cpu, 50),
        "render_cpu_ms_p90": _percentile_ms(all_cpu, 90),
        "per_preset_ms_p50": {p: v["p50"] for p, v in per_preset.items()},
        "per_preset": per_preset,
        "floor_build_s": round(floor.build_s, 3),
        "floor_px": list(floor.shape_px),
        "m_per_px": floor.m_per_px,
        "cv2_threads": cv2.getNumThreads(),
        "cpu_count": os.cpu_count(),
        "load_average_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "opencv": cv2.__version__,
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0
