"""The lane-tracing harness: course resolution, corner zones, one real towing trace."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from harness.trace import TraceOptions, corner_zones, resolve_course, run_trace
from harness.trace.course import CourseError
from harness.trace.metrics import CORNER_MARGIN_M
from harness.trace.outputs import CSV_COLUMNS
from maps import TEST_COURSES as COURSES
from protocol.hospital_map import load_map


@pytest.fixture(scope="module")
def courses():  # type: ignore[no-untyped-def]
    return load_map(COURSES)


def test_corner_zone_is_centred_on_the_taped_corner(courses) -> None:  # type: ignore[no-untyped-def]
    course = resolve_course(courses, course="left-90")
    zones = corner_zones(course.lane, r_arc_m=0.5)
    assert len(zones) == 1
    s0, s1 = zones[0]
    assert s1 - s0 == pytest.approx(2 * (0.5 + CORNER_MARGIN_M))
    corner = next(v for v in course.lane.path[1:-1])
    # the zone's centre is the vertex's arc length along the lane
    pts = course.lane.centreline
    i = int(np.argmin(np.hypot(pts[:, 0] - corner.x, pts[:, 1] - corner.y)))
    s_vertex = float(np.linalg.norm(np.diff(pts[: i + 1], axis=0), axis=1).sum())
    assert (s0 + s1) / 2 == pytest.approx(s_vertex, abs=0.01)


def test_straight_and_curved_courses_have_no_corner_zone(courses) -> None:  # type: ignore[no-untyped-def]
    for name in ("straight", "s-curve", "parallel"):
        assert corner_zones(resolve_course(courses, course=name).lane, 0.5) == []


def test_unknown_course_names_the_course_and_the_known_ones(courses) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(CourseError, match=r"unknown course 'nope' \(known: straight"):
        resolve_course(courses, course="nope")
    with pytest.raises(CourseError, match="no lane of colour 'teal'"):
        resolve_course(courses, color="teal", start="straight-start", end="straight-end")


def test_course_direction_and_start_heading(courses) -> None:  # type: ignore[no-untyped-def]
    course = resolve_course(courses, course="straight")
    assert course.direction == 1
    start = course.start_pose()
    end = course.end.pose
    # the start pose faces the end station
    bearing = math.atan2(end.y - start.y_m, end.x - start.x_m)
    assert abs(math.remainder(bearing - start.yaw_rad, 2 * math.pi)) < math.radians(2)


@pytest.mark.slow
def test_towing_trace_on_the_straight_course(courses, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """The whole stack, docked first, tows 8 m along the straight: the figures are real."""
    out_csv = tmp_path / "run.csv"
    code = main(
        [
            "trace",
            "--map",
            str(COURSES),
            "--course",
            "straight",
            "--mode",
            "towing",
            "--json",
            "--trajectory",
            str(out_csv),
        ]
    )
    result = json.loads(capsys.readouterr().out)
    assert code == 0, result
    assert result["completed"] is True
    assert result["cross_track_rms_m"] < 0.02
    assert result["cross_track_max_m"] < 0.08
    assert result["lane_losses"] == 0
    assert result["coupling_faults"] == 0
    assert result["max_slip_mps"] < 0.01  # the towing command honours the no-slip constraint
    assert result["stop_error_m"] < 0.25
    assert 7.0 < result["distance_m"] < 9.5
    with out_csv.open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) > 300
    # the chair's axle trails the robot centre by l_v = 0.64 m along the lane
    last = rows[-1]
    gap = math.hypot(
        float(last["true_robot_x_m"]) - float(last["true_chair_x_m"]),
        float(last["true_robot_y_m"]) - float(last["true_chair_y_m"]),
    )
    assert gap == pytest.approx(0.64, abs=0.02)


def test_trace_cli_rejects_a_bad_course_without_a_traceback(capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["trace", "--map", str(COURSES), "--course", "loop"])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown course 'loop'" in err
    assert "Traceback" not in err


def test_unknown_wheelchair_is_named(courses) -> None:  # type: ignore[no-untyped-def]
    from harness.trace.runner import TraceError

    course = resolve_course(courses, course="straight")
    with pytest.raises(TraceError, match="unknown model 'rocket'"):
        run_trace(course, TraceOptions(wheelchair="rocket"))


def test_the_lane_prior_is_the_course_lane_in_the_direction_of_travel(courses) -> None:  # type: ignore[no-untyped-def]
    from harness.trace.course import CourseSpec
    from harness.trace.runner import course_lane_prior

    course = resolve_course(courses, course="s-curve")
    np.testing.assert_array_equal(course_lane_prior(course), course.lane.centreline)
    back = CourseSpec(courses, "back", course.lane, course.end, course.start)
    assert back.direction == -1
    np.testing.assert_array_equal(course_lane_prior(back)[0], course.lane.centreline[-1])


def test_no_lane_prior_flags_reach_the_trace_options() -> None:
    import argparse

    from cli.bench import tracking as bench_tracking
    from cli.commands import trace

    parser = argparse.ArgumentParser()
    trace.configure(parser)
    base = ["--map", str(COURSES), "--course", "s-curve"]
    assert parser.parse_args(base).lane_prior is True
    assert parser.parse_args([*base, "--no-lane-prior"]).lane_prior is False
    assert TraceOptions().lane_prior is True
    bench = argparse.ArgumentParser()
    bench_tracking.configure(bench)
    assert bench.parse_args(["--no-lane-prior"]).lane_prior is False
