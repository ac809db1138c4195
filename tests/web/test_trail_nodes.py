"""Trail chunking: stable chunk boundaries, connected chunks, quantised fade."""

from __future__ import annotations

import numpy as np
import pytest

from web.fleet_view import Trail, TrailSpec
from web.trail_nodes import CHUNK_POINTS, FADE_LEVELS, trail_chunks


def test_chunks_connect_and_keep_their_boundaries_as_points_age_out() -> None:
    trail = Trail(TrailSpec(max_points=40, max_age_s=100.0, min_step_m=0.01))
    for i in range(40):
        trail.add(float(i), 0.1 * i, 0.0)
    chunks = trail_chunks(trail, 40.0)
    assert sorted(chunks) == [0, 1, 2]
    assert len(chunks[0].points) == CHUNK_POINTS + 1
    assert chunks[0].points[-1] == pytest.approx(chunks[1].points[0])  # no gap between chunks
    assert chunks[2].points[-1, 0] == pytest.approx(3.9)
    first_of_1 = chunks[1].points.copy()
    for i in range(40, 45):  # five more points push five old ones out
        trail.add(float(i), 0.1 * i, 0.0)
    again = trail_chunks(trail, 45.0)
    assert np.array_equal(again[1].points, first_of_1)  # a full middle chunk does not shift
    assert again[0].points[0, 0] == pytest.approx(0.5)  # only the oldest chunk shrank


def test_chunk_fade_is_quantised_and_older_is_fainter() -> None:
    trail = Trail(TrailSpec(max_points=100, max_age_s=60.0, min_step_m=0.01))
    for i in range(48):
        trail.add(float(i), 0.1 * i, 0.0)
    chunks = trail_chunks(trail, 50.0)
    weights = [chunks[c].weight for c in sorted(chunks)]
    assert weights == sorted(weights)
    assert all(abs(w * FADE_LEVELS - round(w * FADE_LEVELS)) < 1e-9 for w in weights)
    # newest point is 3 s old: 1 - 3/60 = 0.95, quantised to 11/12
    assert weights[-1] == pytest.approx(11 / 12)


def test_a_single_point_draws_nothing() -> None:
    trail = Trail()
    trail.add(0.0, 1.0, 1.0)
    assert trail_chunks(trail, 0.0) == {}
