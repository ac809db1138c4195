"""Close tape colours side by side: each lane's mask keeps to its own tape.

The tape courses red-orange, blue-purple and green-teal lay the followed tape with
its close-hued partner 0.10 m to its left (centre to centre; 5 cm tapes, 5 cm of
floor between). Each frame is rendered by the simulator on the followed tape and
run through the agent's pipeline with the colour calibrated against the map's
tapes; every mask pixel is placed on the floor and counted by the tape it lies on.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from maps import TAPE_COURSES
from protocol.geometry import Pose2D, project_onto_polyline
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import CameraSpec
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.map_colors import map_lane_color
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.settings import VisionSettings
from sim.camera import CameraRenderer

HALF_TAPE_M = 0.025 + 0.01  # [m] half a tape's width, plus a pixel's blur


@cache
def _map() -> HospitalMap:
    return load_map(TAPE_COURSES)


@cache
def _renderer(preset: str) -> CameraRenderer:
    return CameraRenderer(_map(), CameraSpec(), lighting=preset, seed=5)  # type: ignore[arg-type]


def _pose_on(lane_id: str, s_m: float) -> Pose2D:
    line = _map().lane(lane_id).centreline
    i = round(s_m / 0.01)  # the centreline is sampled every centimetre
    heading = math.atan2(*(line[i + 1] - line[i - 1])[::-1])
    return Pose2D(float(line[i][0]), float(line[i][1]), heading)


def _pixels_by_tape(course: str, preset: str, color: LaneColor | None = None) -> dict[str, int]:
    """Mask pixels of the followed colour on the followed tape, on its partner, elsewhere;
    summed over frames along the pair (straight, jog, straight)."""
    hospital = _map()
    followed = hospital.lane(hospital.course(course).lane)
    partner = next(
        lane for lane in hospital.lanes if lane.id.startswith(course) and lane.id != followed.id
    )
    settings = VisionSettings(floor_rgb=hospital.floor.tile_rgb)
    color = color or map_lane_color(hospital, followed, settings)
    perception = LanePerception(CameraSpec(), settings)
    counts = {"followed": 0, "partner": 0, "elsewhere": 0}
    for i, s in enumerate((1.5, 3.0, 4.5, 6.0, 7.5)):
        pose = _pose_on(followed.id, s)
        image = _renderer(preset).render(pose, t_s=0.1 * i, twist_r=(0.5, 0.0, 0.0))
        obs = perception.process(image, color)
        rows, cols = np.nonzero(obs.mask)
        c1 = perception.bev.grid.bev_to_c1(np.column_stack([rows, cols]).astype(np.float64))
        g = pose.compose(CameraSpec().robot_T_c1()).apply(c1)[::4]  # every 4th pixel
        for p in g:
            if abs(project_onto_polyline(followed.centreline, p)[0]) <= HALF_TAPE_M:
                counts["followed"] += 1
            elif abs(project_onto_polyline(partner.centreline, p)[0]) <= HALF_TAPE_M:
                counts["partner"] += 1
            else:
                counts["elsewhere"] += 1
    return counts


@pytest.mark.parametrize("course", ["red-orange", "blue-purple", "green-teal"])
def test_a_mask_beside_its_close_partner_takes_none_of_the_partner(course: str) -> None:
    counts = _pixels_by_tape(course, "nominal")
    assert counts["followed"] >= 2000, counts  # the tape itself is found, all along
    assert counts["partner"] == 0, counts
    assert counts["elsewhere"] <= 0.01 * counts["followed"], counts


@pytest.mark.slow  # twelve pipelines of five rendered frames
@pytest.mark.parametrize("preset", ["glare", "harsh"])
@pytest.mark.parametrize("course", ["red-orange", "blue-purple", "green-teal"])
def test_under_glare_and_harsh_light_neither_tape_of_a_pair_takes_the_other(
    course: str, preset: str
) -> None:
    """Both colours of each pair, followed in turn. Glare bleaches two close tapes toward
    one pale K-means cluster: without the per-pixel hue veto green took 72 pixels of
    teal under glare, orange 84 of red, teal 53 of green under harsh light."""
    hospital = _map()
    first = hospital.lane(hospital.course(course).lane)
    second = next(
        lane for lane in hospital.lanes if lane.id.startswith(course) and lane.id != first.id
    )
    own = _pixels_by_tape(course, preset)
    other = _pixels_by_tape(course, preset, map_lane_color(hospital, second, VisionSettings()))
    mine, theirs = own["followed"], own["partner"]
    assert mine >= 1500 and theirs <= 0.0025 * mine, own
    # following the second colour, "followed" counts its pixels on the first tape
    mine, theirs = other["partner"], other["followed"]
    assert mine >= 1500 and theirs <= 0.0025 * mine, other


def test_red_beside_orange_under_glare_keeps_to_red() -> None:
    counts = _pixels_by_tape("red-orange", "glare")
    assert counts["followed"] >= 2000, counts
    assert counts["partner"] == 0, counts


def test_calibration_narrows_red_where_orange_is_on_the_map() -> None:
    hospital = _map()
    red = hospital.lane(hospital.course("red-orange").lane)
    calibrated = map_lane_color(hospital, red, VisionSettings())
    alone = LaneColor.from_rgb(red.color, red.rgb, hue_margin=VisionSettings().hue_margin)
    # red's hue 178 +- 8 would reach hue 6; orange (13) takes 9..17 and red stops at 5
    assert alone.hue_ranges == ((170, 179), (0, 6))
    assert calibrated.hue_ranges == ((171, 179), (0, 5))
    assert (calibrated.s_min, calibrated.v_min) == (VisionSettings().s_min, VisionSettings().v_min)
