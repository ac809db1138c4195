"""The palette step between K-means and the HSV test: white balance, the floor-tape tube.

The numbers of the first tests are the eight centroids K-means found in the frame
where ``bench rides`` seed 2195 lost the purple lane (harsh light, past ward-b-2):
a dark tape, a bright floor F and four floor shades between F and black.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import CameraSpec
from robot_agent.vision.lane_mask import LaneColor, clean_mask, veto_off_hue
from robot_agent.vision.palette import LanePalette, lane_palette
from robot_agent.vision.pipeline import LanePerception
from robot_agent.vision.quantize import FastQuantizer
from robot_agent.vision.settings import VisionSettings
from sim.camera import CameraRenderer

DEMO_MAP = Path(__file__).resolve().parents[3] / "maps" / "demo_hospital.yaml"
PURPLE_RGB = (130, 50, 160)
FLOOR_BGR = (197, 204, 206)  # VisionSettings.floor_rgb, reversed
SEED_2195_BGR = np.array(
    [
        [78, 77, 66],  # floor shade
        [220, 218, 203],  # glare
        [121, 118, 103],  # floor shade
        [70, 23, 47],  # the tape
        [100, 36, 68],  # the tape in brighter light
        [98, 95, 83],  # floor shade
        [151, 148, 129],  # the floor F
        [72, 64, 59],  # floor shade
    ],
    np.uint8,
)
SEED_2195_COUNTS = np.array([4581, 390, 2599, 1033, 539, 4049, 4636, 2180])


def _purple() -> LaneColor:
    return LaneColor.from_rgb("purple", PURPLE_RGB, hue_margin=VisionSettings().hue_margin)


def _seed_2195_palette() -> LanePalette:
    s = VisionSettings()
    return lane_palette(
        SEED_2195_BGR, SEED_2195_COUNTS, _purple(), floor_bgr=FLOOR_BGR, max_gain=s.wb_max_gain
    )


def test_floor_shades_between_the_floor_and_a_dark_tape_are_floor() -> None:
    palette = _seed_2195_palette()
    verdicts = palette.classify(SEED_2195_BGR)
    # before the shade test the tube rule made the shades at 52 % and 44 % of the floor's
    # brightness (rows 0 and 7) tape: half the frame was purple
    assert verdicts.tolist() == [0, 0, 0, 255, 255, 0, 0, 0]
    assert palette.keep.tolist() == [True, True, True, True, False, True, True, True]


@pytest.mark.parametrize("k", [0.35, 0.45, 0.55, 0.65, 0.8])
def test_a_dimmed_floor_is_never_tape(k: float) -> None:
    palette = _seed_2195_palette()
    floor = SEED_2195_BGR[6].astype(np.float64)
    assert palette.classify((k * floor)[None]).tolist() == [0], f"floor at {k:.0%} light"


@pytest.mark.parametrize(("coverage", "verdict"), [(0.2, 0), (0.4, 0), (0.6, 255), (0.8, 255)])
def test_tape_floor_mixes_split_at_half_coverage(coverage: float, verdict: int) -> None:
    palette = _seed_2195_palette()
    axis = palette.axis
    assert axis is not None
    raw = ((1.0 - coverage) * axis.floor + coverage * axis.tape) / palette.gains_bgr
    assert palette.classify(raw[None]).tolist() == [verdict]
    assert palette.requantize(raw[None]).tolist() == [
        np.rint(axis.tape if verdict else axis.floor).astype(int).tolist()
    ]


@cache
def _demo_map() -> HospitalMap:
    return load_map(DEMO_MAP)


@pytest.mark.slow
def test_the_harsh_shadow_on_the_purple_lane_is_not_tape() -> None:
    """The frame of seed 2195 at t = 26.3 s, heading west along purple-ward-b at x = 40.3 m:
    under harsh light the far half of the view is shadowed floor. It was traced as a right
    turn with about 20 % of the BEV purple; the tape covers 9 %."""
    hospital = _demo_map()
    lane = hospital.lane("purple-ward-b")
    camera = CameraSpec()
    renderer = CameraRenderer(hospital, camera, lighting="harsh", seed=2195)
    perception = LanePerception(camera)
    color = LaneColor.from_rgb(lane.color, lane.rgb, hue_margin=perception.settings.hue_margin)
    pose = Pose2D(40.31, 17.20, math.radians(-179.0))
    obs = perception.process(renderer.render(pose, t_s=26.28, twist_r=(0.8, 0.0, 0.0)), color)
    share = float((obs.mask > 0).mean())
    assert share < 0.12, f"{share:.0%} of the BEV passed for purple tape"
    assert obs.corner is None and obs.straight
    # the tape runs along y = 17.2 m: in C1 (heading west, 1 deg off) it stays near y = 0
    assert float(np.abs(obs.centreline_c1[:, 1]).max()) < 0.03


def test_a_colour_moved_less_than_its_margin_keeps_its_verdict() -> None:
    """The margin bounds how far (balanced colour units) a colour may move: the fast
    pipeline decides a whole colour bin by its centre when the bin fits inside it."""
    palette = _seed_2195_palette()
    rng = np.random.default_rng(7)
    colours = rng.uniform(0.0, 255.0, (4000, 3))
    # half of them near the floor-tape segment, where the tube rule decides
    axis = palette.axis
    assert axis is not None
    share = rng.uniform(0.0, 1.0, (2000, 1))
    mixes = (1.0 - share) * axis.floor + share * axis.tape + rng.normal(0.0, 6.0, (2000, 3))
    colours[:2000] = mixes / palette.gains_bgr
    verdict, margin = palette.classify_with_margin(colours)
    assert np.array_equal(verdict, palette.classify(colours))
    assert 200 < np.count_nonzero(verdict) < 3800, "both verdicts occur"
    direction = rng.normal(size=colours.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    finite = np.isfinite(margin)
    step = np.where(finite, 0.999 * margin, 50.0)[:, None] * direction  # balanced units
    assert np.array_equal(palette.classify(colours + step / palette.gains_bgr), verdict)


def test_the_fast_mask_is_the_per_pixel_verdict_of_every_pixel() -> None:
    """Bins decided by their centre plus doubtful bins decided pixel by pixel give the
    mask the palette's verdict on each pixel gives (after the same hue veto and
    morphology)."""
    hospital = _demo_map()
    lane = hospital.lane("purple-ward-b")
    camera = CameraSpec()
    renderer = CameraRenderer(hospital, camera, lighting="harsh", seed=2195)
    perception = LanePerception(camera)
    s = perception.settings
    color = LaneColor.from_rgb(lane.color, lane.rgb, hue_margin=s.hue_margin)
    for t_s, x_m in ((26.28, 40.31), (27.0, 39.8), (28.0, 39.1)):
        image = renderer.render(Pose2D(x_m, 17.2, math.radians(-179.0)), t_s=t_s)
        obs = perception.process(image, color)
        q = FastQuantizer(s.kmeans()).quantize(obs.bev_bgr)
        palette = lane_palette(
            q.palette_bgr, q.counts, color, floor_bgr=FLOOR_BGR, max_gain=s.wb_max_gain
        )
        every_pixel = palette.classify(obs.bev_bgr.reshape(-1, 3)).reshape(obs.mask.shape)
        assert s.hue_veto_margin is not None  # and each pixel's own hue has its say
        every_pixel = veto_off_hue(every_pixel, obs.bev_bgr, palette.gains_bgr, color,
                                   margin=s.hue_veto_margin)  # fmt: skip
        assert np.array_equal(clean_mask(every_pixel, s.morph_kernel_px), obs.mask)
        assert 0.03 < float((obs.mask > 0).mean()) < 0.2
