"""LanePerception end to end on synthetic frames drawn in C1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vision_scenes import Plan, arc_lane, corner_lane, hsv_bgr, straight

from protocol.geometry import project_onto_polyline
from protocol.robot import CameraSpec
from robot_agent.vision.bev import BevError
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.settings import VisionSettings

YELLOW, BLUE, RED = hsv_bgr(28), hsv_bgr(110), hsv_bgr(178)


def _max_offset(line: np.ndarray, points: np.ndarray) -> float:
    return max(abs(project_onto_polyline(line, p)[0]) for p in points)


def _spacing(points: np.ndarray) -> np.ndarray:
    return np.hypot(*np.diff(points, axis=0).T)


def test_followed_tape_is_picked_between_parallel_tapes_of_other_colours() -> None:
    yellow = straight(0.02, 0.08)
    plan = (
        Plan()
        .lane(yellow, YELLOW)
        .lane(straight(0.12, 0.08), BLUE)
        .lane(straight(-0.08, 0.08), RED)
    )
    obs = LanePerception(CameraSpec()).process(plan.render(noise=2.0), LaneColor.named("yellow"))
    assert obs.lane_found and obs.straight and obs.corner is None
    assert _max_offset(yellow, obs.centreline_c1) < 0.005
    assert obs.centreline_c1[0][0] == pytest.approx(VisionSettings().bev_x_min_m, abs=0.01)
    assert np.all(np.abs(_spacing(obs.waypoints_c1) - 0.10) < 1e-3)
    assert 7 <= len(obs.waypoints_c1) <= VisionSettings().max_waypoints  # 0.7 m in view


def test_blob_nearest_to_the_previous_lateral_offset_wins() -> None:
    perception = LanePerception(CameraSpec())
    left, right = straight(0.12), straight(-0.12)
    only_left = Plan().lane(left, YELLOW).render()
    both = Plan().lane(left, YELLOW).lane(right, YELLOW).render()
    perception.process(only_left, LaneColor.named("yellow"))
    obs = perception.process(both, LaneColor.named("yellow"))
    assert _max_offset(left, obs.centreline_c1) < 0.005


@pytest.mark.parametrize("left", [True, False])
def test_curved_lane_centreline_and_spacing(left: bool) -> None:
    lane = arc_lane(0.6, left=left, y0_m=0.0)
    obs = LanePerception(CameraSpec()).process(Plan().lane(lane, RED).render(noise=2.0),
                                               LaneColor.named("red"))  # fmt: skip
    assert obs.lane_found and obs.corner is None and not obs.straight
    assert _max_offset(lane, obs.centreline_c1) < 0.005
    assert np.all(np.abs(_spacing(obs.waypoints_c1) - 0.10) < 1e-3)
    bends_left = obs.centreline_c1[-1][1] > obs.centreline_c1[0][1]
    assert bends_left == left


@pytest.mark.parametrize("left", [True, False])
def test_square_corner_gives_the_virtual_arc(left: bool) -> None:
    lane = corner_lane(0.85, left=left)
    obs = LanePerception(CameraSpec()).process(Plan().lane(lane, BLUE).render(noise=2.0),
                                               LaneColor.named("blue"))  # fmt: skip
    corner = obs.corner
    assert corner is not None and not obs.straight
    assert np.hypot(*(corner.vertex - lane[1])) < 0.01
    assert corner.turn_rad == pytest.approx(math.copysign(math.pi / 2, 1.0 if left else -1.0))
    assert corner.arc.radius_m == VisionSettings().r_arc_m
    assert np.all(np.abs(_spacing(obs.waypoints_c1) - 0.10) < 1e-3)
    # the centreline goes through the vertex, the waypoints round it
    assert min(np.hypot(*(obs.centreline_c1 - lane[1]).T)) < 0.01
    assert min(np.hypot(*(obs.waypoints_c1 - lane[1]).T)) > 0.15


def test_no_tape_in_view_reports_lane_lost() -> None:
    obs = LanePerception(CameraSpec()).process(Plan().render(noise=2.0), LaneColor.named("red"))
    assert not obs.lane_found
    assert obs.waypoints_c1.shape == (0, 2) and obs.corner is None
    assert obs.timings.total_ms >= obs.timings.quantize_ms >= 0.0


def test_reference_pipeline_agrees_on_the_centreline() -> None:
    lane = straight(-0.03, -0.1)
    image = Plan().lane(lane, YELLOW).lane(straight(0.07, -0.1), RED).render(noise=2.0)
    fast = LanePerception(CameraSpec()).process(image, LaneColor.named("yellow"))
    ref = LanePerception(CameraSpec(), quantizer="reference").process(
        image, LaneColor.named("yellow")
    )
    assert _max_offset(lane, fast.centreline_c1) < 0.005
    assert _max_offset(lane, ref.centreline_c1) < 0.005


@pytest.mark.parametrize(
    ("variable", "floor", "tape_bgr"),
    [
        ("TOWFLEET_VISION_S_MIN", 160, hsv_bgr(28, s=110)),
        ("TOWFLEET_VISION_V_MIN", 140, hsv_bgr(28, v=100)),
    ],
)
def test_a_raised_floor_in_the_settings_drops_a_faint_tape_from_the_mask(
    monkeypatch: pytest.MonkeyPatch, variable: str, floor: int, tape_bgr: tuple[int, int, int]
) -> None:
    image = Plan().lane(straight(0.0, 0.0), tape_bgr).render(noise=2.0)
    yellow = LaneColor.named("yellow")
    default = LanePerception(CameraSpec()).process(image, yellow)
    monkeypatch.setenv(variable, str(floor))
    raised = LanePerception(CameraSpec(), VisionSettings()).process(image, yellow)
    assert default.lane_found and np.count_nonzero(default.mask) > 1000
    assert not raised.lane_found and np.count_nonzero(raised.mask) == 0


def test_wrong_frame_size_names_both_sizes() -> None:
    with pytest.raises(BevError, match="image is 320x240, the camera calibration is 640x480"):
        LanePerception(CameraSpec()).process(np.zeros((240, 320, 3), np.uint8),
                                             LaneColor.named("red"))  # fmt: skip


def test_settings_reject_an_inverted_extent() -> None:
    with pytest.raises(ValueError, match="bev_x_max_m"):
        VisionSettings(bev_x_min_m=1.2, bev_x_max_m=0.5)
