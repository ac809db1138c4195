"""``towfleet bench vision``: the frames it measures on, and its user-facing errors."""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from cli.bench import vision as bench_vision
from cli.bench.vision import (
    CAMERA_RATE_HZ,
    CLIP_FRAMES,
    SPEED_RANGE_MPS,
    configure,
    course_poses,
)
from cli.errors import CliError
from maps import TEST_COURSES as MAP_PATH
from protocol.geometry import project_onto_polyline
from protocol.hospital_map import MapError, load_map


def test_poses_stream_like_a_camera_in_clips_along_the_course() -> None:
    hospital = load_map(MAP_PATH)
    course = hospital.course("s-curve")
    line = hospital.lane(course.lane).centreline
    poses = course_poses(hospital, course, 25, np.random.default_rng(0))
    assert len(poses) == 25
    clips = [poses[i : i + CLIP_FRAMES] for i in range(0, 25, CLIP_FRAMES)]
    assert [len(c) for c in clips] == [10, 10, 5]
    for clip in clips:
        speed = clip[0][1]
        assert SPEED_RANGE_MPS[0] <= speed <= SPEED_RANGE_MPS[1]
        steps = [a[0].distance_to(b[0]) for a, b in itertools.pairwise(clip)]
        assert np.allclose(steps, speed / CAMERA_RATE_HZ, rtol=0.05), "one camera period apart"
        dts = np.diff([t for _, _, t in clip])
        assert np.allclose(dts, 1.0 / CAMERA_RATE_HZ)
    for pose, _, _ in poses:
        offset, _, heading = project_onto_polyline(line, np.array([pose.x_m, pose.y_m]))
        assert abs(offset) <= 0.05 + 1e-9
        assert abs(math.remainder(pose.yaw_rad - heading, 2 * math.pi)) < math.radians(15)
    starts = [c[0][0] for c in clips]
    assert starts[0].distance_to(starts[-1]) > 3.0, "clips spread along the course"


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(list(argv))


def test_missing_map_is_a_one_line_error_naming_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere.yaml"
    with pytest.raises(MapError, match=r"nowhere\.yaml: no such map file"):
        bench_vision.run(_args("--map", str(missing)))


def test_a_map_without_courses_is_refused(tmp_path: Path) -> None:
    text = MAP_PATH.read_text(encoding="utf-8")
    head = text.split("\ncourses:")[0]
    bare = tmp_path / "bare.yaml"
    bare.write_text(head + "\n", encoding="utf-8")
    with pytest.raises(CliError, match="no test courses"):
        bench_vision.run(_args("--map", str(bare)))


def test_too_few_frames_is_refused() -> None:
    with pytest.raises(CliError, match="--frames must be at least 2"):
        bench_vision.run(_args("--frames", "1"))
