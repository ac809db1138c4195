"""Trail segments: a colour per point, quantised fade, older fainter."""

from __future__ import annotations

import numpy as np
import pytest

from web.fleet_view import Trail, TrailSpec
from web.parts import simplified
from web.trail_nodes import FADE_LEVELS, Z_TRAIL_M, trail_segments


def test_segments_connect_the_points_with_a_fading_colour_per_point() -> None:
    trail = Trail(TrailSpec(max_points=100, max_age_s=60.0, min_step_m=0.01))
    for i in range(48):
        trail.add(float(i), 0.1 * i, 0.05 * (i % 2))  # swerving: every point is kept
    seg, rgb = trail_segments(trail.xy(), trail.fade(50.0), (200, 0, 0), (100, 100, 100))
    assert seg.shape == rgb.shape == (47, 2, 3)
    assert np.array_equal(seg[1:, 0], seg[:-1, 1])  # each segment starts where the last ended
    assert seg[0, 0] == pytest.approx((0.0, 0.0, Z_TRAIL_M))
    assert seg[-1, 1] == pytest.approx((4.7, 0.05, Z_TRAIL_M))
    assert np.array_equal(rgb[1:, 0], rgb[:-1, 1])  # a point has one colour in both segments
    red = rgb[:, :, 0].astype(int).ravel()
    assert np.all(np.diff(red) >= 0)  # older is fainter (closer to the floor's 100)
    # the newest point is 3 s old: w = 1 - 3/60 = 0.95, quantised to 11/12
    assert red[-1] == round(100 + 11 / 12 * 100)
    w = (red - 100) / 100
    assert np.allclose(w * FADE_LEVELS, np.round(w * FADE_LEVELS), atol=0.07)


def test_a_single_point_draws_nothing() -> None:
    trail = Trail()
    trail.add(0.0, 1.0, 1.0)
    seg, rgb = trail_segments(trail.xy(), trail.fade(0.0), (1, 2, 3), (0, 0, 0))
    assert seg.shape == rgb.shape == (0, 2, 3)


def test_a_straight_run_is_one_segment_fading_from_end_to_end() -> None:
    trail = Trail(TrailSpec(max_points=100, max_age_s=60.0, min_step_m=0.01))
    for i in range(30):
        trail.add(float(i), 0.1 * i, 0.002 * (i % 2))  # 2 mm of jitter: within 1 cm
    seg, rgb = trail_segments(trail.xy(), trail.fade(30.0), (200, 0, 0), (100, 100, 100))
    assert seg.shape == (1, 2, 3)
    assert seg[0, 0, :2] == pytest.approx((0.0, 0.0)) and seg[0, 1, 0] == pytest.approx(2.9)
    assert rgb[0, 0, 0] < rgb[0, 1, 0]  # the oldest end is the faintest


def test_simplified_keeps_the_ends_and_a_turn_back() -> None:
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    assert simplified(line, 0.01).tolist() == [0, 2, 3]  # the 180 degree turn stays
    t = np.linspace(0.0, np.pi, 50)
    arc = np.column_stack([np.cos(t), np.sin(t)])
    kept = simplified(arc, 0.01)
    assert kept[0] == 0 and kept[-1] == 49 and 8 < len(kept) < 30
    assert simplified(np.zeros((1, 2)), 0.01).tolist() == [0]
