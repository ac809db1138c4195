"""The pipeline on the simulator's rendered frames of the shipped test courses.

Truth is the map's lane centreline seen from the pose the frame was rendered
at; the agent code itself never sees it. The map is required: it ships with
the repository.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from protocol.geometry import Pose2D, project_onto_polyline
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import CameraSpec
from robot_agent.vision.lane_mask import LaneColor, calibrate
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.settings import VisionSettings
from sim.camera import CameraRenderer

MAP_PATH = Path(__file__).resolve().parents[3] / "maps" / "test_courses.yaml"
TOLERANCE_M = 0.015


@cache
def _map() -> HospitalMap:
    return load_map(MAP_PATH)


@cache
def _renderer(preset: str) -> CameraRenderer:
    return CameraRenderer(_map(), CameraSpec(), lighting=preset, seed=3)  # type: ignore[arg-type]


def _colors() -> dict[str, LaneColor]:
    s = VisionSettings()
    return calibrate(
        {lane.color: lane.rgb for lane in _map().lanes}, max_margin=s.hue_margin, s_min=s.s_min
    )


def _poses(lane_id: str, arc_lengths_m: list[float]) -> list[Pose2D]:
    line = _map().lane(lane_id).centreline
    out = []
    for s in arc_lengths_m:
        i = round(s / 0.01)  # the centreline is sampled every centimetre
        heading = math.atan2(*(line[i + 1] - line[i - 1])[::-1])
        lateral = 0.02 * math.sin(7.0 * s)  # a little cross-track error
        x = line[i][0] - lateral * math.sin(heading)
        y = line[i][1] + lateral * math.cos(heading)
        out.append(Pose2D(float(x), float(y), heading + 0.04 * math.cos(5.0 * s)))
    return out


def _max_offset(preset: str, course: str, arc_lengths_m: list[float]) -> float:
    hospital = _map()
    lane = hospital.lane(hospital.course(course).lane)
    perception = LanePerception(CameraSpec(), VisionSettings(floor_rgb=hospital.floor.tile_rgb))
    worst = 0.0
    for i, pose in enumerate(_poses(lane.id, arc_lengths_m)):
        image = _renderer(preset).render(pose, t_s=0.1 * i, twist_r=(0.5, 0.0, 0.0))
        obs = perception.process(image, _colors()[lane.color])
        assert obs.lane_found, f"{course} at s={arc_lengths_m[i]} m: lane not found"
        assert obs.corner is None
        g = pose.compose(CameraSpec().robot_T_c1()).apply(obs.centreline_c1)
        worst = max(worst, max(abs(project_onto_polyline(lane.centreline, p)[0]) for p in g))
    return worst


@pytest.mark.parametrize(
    ("course", "arc_lengths_m"),
    [
        ("straight", [1.5, 3.0, 4.5, 6.0]),  # red tape: hues on both sides of 0/180
        ("s-curve", [3.0, 4.2, 5.4, 6.6]),  # 1.25 m arcs
        ("parallel", [2.5, 3.7, 5.5]),  # yellow between red and blue 10 cm away
    ],
)
def test_centreline_lies_on_the_true_lane_nominal(course: str, arc_lengths_m: list[float]) -> None:
    assert _max_offset("nominal", course, arc_lengths_m) <= TOLERANCE_M


def test_centreline_lies_on_the_true_lane_under_glare() -> None:
    assert _max_offset("glare", "parallel", [2.5, 3.7, 5.5]) <= TOLERANCE_M


def test_corner_course_vertex_is_found_ahead() -> None:
    hospital = _map()
    lane = hospital.lane(hospital.course("left-90").lane)
    vertex = np.array([lane.path[1].x, lane.path[1].y])
    perception = LanePerception(CameraSpec())
    line = lane.centreline
    i = round((np.hypot(*(vertex - line[0])) - 1.2) / 0.01)  # 1.2 m before the vertex
    pose = Pose2D(float(line[i][0]), float(line[i][1]), math.atan2(*(line[i + 1] - line[i])[::-1]))
    obs = perception.process(_renderer("nominal").render(pose), _colors()[lane.color])
    assert obs.corner is not None
    seen = pose.compose(CameraSpec().robot_T_c1()).apply(obs.corner.vertex)[0]
    assert np.hypot(*(seen - vertex)) < 0.02
    assert obs.corner.turn_rad == pytest.approx(math.pi / 2)
