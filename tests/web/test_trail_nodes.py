"""Trail segments: a colour per point, quantised fade, older fainter."""

from __future__ import annotations

import numpy as np
import pytest

from web.fleet_view import Trail, TrailSpec
from web.trail_nodes import FADE_LEVELS, Z_TRAIL_M, trail_segments


def test_segments_connect_the_points_with_a_fading_colour_per_point() -> None:
    trail = Trail(TrailSpec(max_points=100, max_age_s=60.0, min_step_m=0.01))
    for i in range(48):
        trail.add(float(i), 0.1 * i, 0.0)
    seg, rgb = trail_segments(trail.xy(), trail.fade(50.0), (200, 0, 0), (100, 100, 100))
    assert seg.shape == rgb.shape == (47, 2, 3)
    assert np.array_equal(seg[1:, 0], seg[:-1, 1])  # each segment starts where the last ended
    assert seg[0, 0] == pytest.approx((0.0, 0.0, Z_TRAIL_M))
    assert seg[-1, 1] == pytest.approx((4.7, 0.0, Z_TRAIL_M))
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
