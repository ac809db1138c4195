"""EdgePath's projection matches the reference polyline projection, cached or not."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import project_onto_polyline
from robot_agent.mission.edge_path import EdgePath

coord = st.floats(min_value=-30.0, max_value=30.0, allow_nan=False)


@given(
    st.lists(st.tuples(coord, coord), min_size=2, max_size=12),
    st.lists(st.tuples(coord, coord), min_size=1, max_size=6),
)
def test_progress_and_cross_track_match_the_polyline_projection(
    vertices: list[tuple[float, float]], queries: list[tuple[float, float]]
) -> None:
    points = np.array(vertices, dtype=np.float64)
    path = EdgePath(points)
    for q in [*queries, *queries[::-1]]:  # repeated points come from the one-entry memo
        d, s, _ = project_onto_polyline(points, np.array(q))
        assert path.progress_m(q) == pytest.approx(s, abs=1e-9)
        assert path.cross_track_m(q) == pytest.approx(d, abs=1e-9)


def test_a_point_left_of_travel_is_positive_and_progress_is_its_foot() -> None:
    path = EdgePath(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]]))
    assert path.progress_m((1.5, 0.2)) == pytest.approx(1.5)
    assert path.cross_track_m((1.5, 0.2)) == pytest.approx(0.2)
    assert path.cross_track_m((1.5, -0.3)) == pytest.approx(-0.3)
    assert path.progress_m((4.5, 2.0)) == pytest.approx(6.0)  # 4 m, then 2 m up the second leg
    assert path.cross_track_m((4.5, 2.0)) == pytest.approx(-0.5)  # right of travel (+y)
