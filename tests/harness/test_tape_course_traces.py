"""The whole stack on the tape courses: a 0.4 m taped arc and sharp 45-135 degree corners.

Each run is one ``towfleet trace`` (towing runs dock onto the chair first): the
agent sees only the simulated camera, pose sensor and wheels; the figures come
from the simulator's ground truth. The corners' cross-track r.m.s. leaves out the
virtual arc's zone around each vertex (harness/trace/metrics.py).
"""

from __future__ import annotations

import pytest

from harness.trace import TraceOptions, resolve_course, run_trace
from maps import TAPE_COURSES
from protocol.hospital_map import load_map


def _trace(course: str, mode: str) -> dict[str, object]:
    spec = resolve_course(load_map(TAPE_COURSES), course=course)
    return run_trace(spec, TraceOptions(mode=mode)).metrics.as_dict()  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.parametrize(("mode", "rms_max_m"), [("towing", 0.035), ("standalone", 0.03)])
def test_a_0_4_m_taped_arc_is_followed_to_the_end_station(mode: str, rms_max_m: float) -> None:
    """A left then a right 90 degree arc of 0.4 m: the tape leaves the 0.58 m wide view."""
    m = _trace("arc-40cm", mode)
    assert m["outcome"] == "completed", m
    assert m["lane_losses"] == 0
    assert m["cross_track_rms_m"] <= rms_max_m, m  # type: ignore[operator]
    assert m["stop_error_m"] <= 0.06, m  # type: ignore[operator]


@pytest.mark.slow
@pytest.mark.parametrize("course", ["left-45", "right-45", "left-135", "right-135"])
def test_a_sharp_taped_corner_is_rounded_and_the_exit_followed(course: str) -> None:
    m = _trace(course, "towing")
    assert m["outcome"] == "completed", m
    assert m["lane_losses"] == 0
    assert m["cross_track_rms_m"] <= 0.02, m  # type: ignore[operator]
