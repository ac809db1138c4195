"""HSV hue ranges and binarisation: red across the 0/180 wrap, calibration from map RGB."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from robot_agent.vision.lane_mask import (
    DEFAULT_S_MIN,
    DEFAULT_V_MIN,
    LaneColor,
    LaneColorError,
    binarize_hsv,
    calibrate,
    hue_ranges_around,
    lane_mask,
    mask_iou,
    rgb_to_hsv,
    veto_off_hue,
)
from robot_agent.vision.settings import VisionSettings


def _patches(hues: list[int], s: int = 220, v: int = 200) -> NDArray[np.uint8]:
    """A grey BEV with one 20x20 patch per hue, left to right (BGR uint8)."""
    hsv = np.zeros((40, 40 * len(hues), 3), np.uint8)
    hsv[..., 1], hsv[..., 2] = 10, 190  # unsaturated floor
    for i, h in enumerate(hues):
        hsv[10:30, 40 * i + 10 : 40 * i + 30] = (h, s, v)
    return np.asarray(cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR), np.uint8)


def _found(mask: np.ndarray, i: int) -> float:
    return float((mask[10:30, 40 * i + 10 : 40 * i + 30] > 0).mean())


def test_red_is_found_on_both_sides_of_the_hue_wrap() -> None:
    red = LaneColor.named("red")
    assert len(red.hue_ranges) == 2  # one range below 180, one above 0
    bev = _patches([178, 2, 90])
    hsv = np.asarray(cv2.cvtColor(bev, cv2.COLOR_BGR2HSV), np.uint8)
    assert hsv[20, 20, 0] == 178 and hsv[20, 60, 0] == 2
    mask = binarize_hsv(hsv, red)
    assert _found(mask, 0) == 1.0, "hue 178 (just below the wrap) must be red"
    assert _found(mask, 1) == 1.0, "hue 2 (just above the wrap) must be red"
    assert _found(mask, 2) == 0.0, "green is not red"
    assert (mask[:, :8] == 0).all(), "the unsaturated floor is not red"


def test_calibrated_red_from_map_rgb_also_spans_the_wrap() -> None:
    red = LaneColor.from_rgb("red", (200, 30, 40), hue_margin=8)  # hue ~178
    mask = lane_mask(_patches([176, 3]), red, kernel_px=3)
    # the elliptic opening rounds the patches' corners, nothing more
    assert _found(mask, 0) > 0.98 and _found(mask, 1) > 0.98


def test_hue_ranges_split_at_the_wrap() -> None:
    assert hue_ranges_around(2, 8) == ((174, 179), (0, 10))
    assert hue_ranges_around(176, 8) == ((168, 179), (0, 4))
    assert hue_ranges_around(60, 10) == ((50, 70),)


def test_saturation_floor_rejects_grey_and_glare() -> None:
    yellow = LaneColor.named("yellow")
    hsv = np.asarray(cv2.cvtColor(_patches([28, 28], s=30), cv2.COLOR_BGR2HSV), np.uint8)
    mask = binarize_hsv(hsv, yellow)
    assert not mask.any(), "a washed-out yellow (S=30) is below the saturation floor"


def test_the_settings_floors_default_to_the_colours_own_and_stop_at_a_pale_tapes_caps() -> None:
    vision = VisionSettings()
    assert (vision.s_min, vision.v_min) == (DEFAULT_S_MIN, DEFAULT_V_MIN)
    red = LaneColor.from_rgb("red", (200, 30, 40), hue_margin=8)
    assert red.with_floors(vision.s_min, vision.v_min) is red  # today's masks, unchanged
    pale = LaneColor.from_rgb("pale-blue", (150, 170, 200), hue_margin=8)  # S 64, V 200
    assert (pale.s_min, pale.v_min) == (32, 50)
    assert (pale.with_floors(160, 140).s_min, pale.with_floors(160, 140).v_min) == (32, 100)
    assert LaneColor.named("red").with_floors(160, 140).s_min == 160


def test_calibration_keeps_neighbouring_tapes_apart() -> None:
    colours = calibrate(
        {"red": (200, 30, 40), "orange": (230, 110, 20), "yellow": (235, 185, 20)},
        max_margin=12,
    )
    hues = {
        name: rgb_to_hsv(rgb)[0]
        for name, rgb in {
            "red": (200, 30, 40),
            "orange": (230, 110, 20),
            "yellow": (235, 185, 20),
        }.items()
    }
    for name, color in colours.items():
        assert any(lo <= hues[name] <= hi for lo, hi in color.hue_ranges)
        for other, h in hues.items():
            if other != name:
                assert not any(lo <= h <= hi for lo, hi in color.hue_ranges), (name, other)


def test_two_tapes_with_one_hue_are_refused() -> None:
    with pytest.raises(LaneColorError, match="same hue"):
        calibrate({"red": (200, 30, 40), "crimson": (200, 30, 40)}, max_margin=8)


def test_unknown_colour_name_lists_the_known_ones() -> None:
    with pytest.raises(LaneColorError, match=r"unknown lane colour 'teal'.*red, orange"):
        LaneColor.named("teal")


def test_bad_hue_range_names_the_colour() -> None:
    with pytest.raises(LaneColorError, match=r"'pink'.*hue range"):
        LaneColor("pink", ((170, 190),))


def test_mask_iou() -> None:
    a = np.zeros((10, 10), np.uint8)
    b = a.copy()
    assert mask_iou(a, b) is None
    a[0:4], b[2:6] = 255, 255
    assert mask_iou(a, b) == pytest.approx(20 / 60)


def test_a_pixel_plainly_of_another_hue_loses_its_clusters_lane_verdict() -> None:
    green = LaneColor.from_rgb("green", (20, 150, 70), hue_margin=8)  # hue 64..80
    # BGR pixels, all in the cluster's mask: teal glare (hue 90, s 135), pale teal
    # (hue 90, s 40: its hue is not to be trusted), green glare (hue 77), bleached green
    pixels = np.array([[[191, 190, 90], [200, 200, 170], [150, 230, 130], [200, 240, 190]]],
                      np.uint8)  # fmt: skip
    mask = np.full((1, 4), 255, np.uint8)
    kept = veto_off_hue(mask, pixels, np.ones(3), green, margin=6)
    assert kept.tolist() == [[0, 255, 255, 255]]
    # the white balance is applied first: gains that make the teal pixel green keep it
    assert veto_off_hue(mask, pixels, np.array([0.7, 1.0, 1.0]), green, margin=6)[0, 0] == 255
    # red straddles hue 0: 2 is inside 171..5, 12 is 7 past its end
    red = LaneColor("red", ((171, 179), (0, 5)))
    reds = cv2.cvtColor(np.array([[[2, 200, 200], [12, 200, 200], [168, 200, 200]]], np.uint8),
                        cv2.COLOR_HSV2BGR)  # fmt: skip
    assert veto_off_hue(np.full((1, 3), 255, np.uint8), reds, np.ones(3), red,
                        margin=6).tolist() == [[255, 0, 255]]  # fmt: skip
