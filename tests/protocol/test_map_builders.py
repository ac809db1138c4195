"""The map builders in maps/tools: committed YAML is their output; offset tapes are exact."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from protocol.geometry import project_onto_polyline
from protocol.hospital_map import Lane, load_map

Tools = Callable[[str], ModuleType]
MAPS_DIR = Path(__file__).resolve().parents[2] / "maps"


@pytest.mark.parametrize(
    ("builder", "file_name"),
    [
        ("build_demo_hospital", "demo_hospital.yaml"),
        ("build_test_courses", "test_courses.yaml"),
        ("build_tape_courses", "tape_courses.yaml"),
    ],
)
def test_committed_yaml_is_the_builders_output(
    map_tools: Tools, builder: str, file_name: str
) -> None:
    text = map_tools("mapgen").to_yaml(map_tools(builder).build())
    committed = (MAPS_DIR / file_name).read_text(encoding="utf-8")
    assert committed == text, "maps/ is stale: regenerate it with `python -m maps.tools`"


def test_check_mode_reports_a_stale_file(map_tools: Tools, tmp_path: Path) -> None:
    mapgen = map_tools("mapgen")
    data = map_tools("build_test_courses").build()
    path = tmp_path / "courses.yaml"
    assert mapgen.write_or_check(path, data, check=False)
    assert mapgen.write_or_check(path, data, check=True)
    path.write_text(path.read_text(encoding="utf-8").replace("seed: 11", "seed: 12"))
    assert not mapgen.write_or_check(path, data, check=True)
    assert load_map(path).floor.seed == 12  # what was written is a loadable map


def _lane(path: list[Any], mapgen: ModuleType, lane_id: str) -> Lane:
    raw = [mapgen._vertex(v) for v in path]
    return Lane.model_validate({"id": lane_id, "color": "red", "rgb": [200, 30, 40], "path": raw})


def _self_clearance_m(line: np.ndarray) -> float:
    """Closest approach of two parts of a polyline more than 2 m apart along it."""
    pts = line[::10]
    s = np.arange(len(pts)) * 0.1
    far = np.abs(s[:, None] - s[None, :]) > 2.0
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    return float(d[far].min()) if far.any() else np.inf


turn_deg = st.one_of(st.floats(20.0, 100.0), st.floats(-100.0, -20.0))


@st.composite
def polylines(draw: st.DrawFn, *, rounded: bool) -> list[tuple[float, float, float | None]]:
    """A polyline of 2-4 segments 3.5-6 m long turning 20-100 degrees at each vertex."""
    n = draw(st.integers(2, 4))
    heading = draw(st.floats(-math.pi, math.pi))
    x, y = 10.0, 10.0
    points: list[tuple[float, float, float | None]] = [(x, y, None)]
    for i in range(n):
        length = draw(st.floats(3.5, 6.0))
        x, y = x + length * math.cos(heading), y + length * math.sin(heading)
        radius = draw(st.floats(0.5, 1.0)) if rounded and i < n - 1 else None
        points.append((x, y, radius))
        heading += math.radians(draw(turn_deg))
    return points


@settings(max_examples=40, deadline=None)
@given(polylines(rounded=False), st.floats(-0.3, 0.3).filter(lambda d: abs(d) > 0.02))
def test_offset_segments_stay_parallel_at_the_offset(
    map_tools: Tools, points: list[tuple[float, float, float | None]], offset_m: float
) -> None:
    mapgen = map_tools("mapgen")
    ref = [mapgen.V(x, y, r) for x, y, r in points]
    off = mapgen.offset_path(ref, offset_m)
    for i in range(len(ref) - 1):
        a, b = np.array([ref[i].x, ref[i].y]), np.array([ref[i + 1].x, ref[i + 1].y])
        left = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        for v in (off[i], off[i + 1]):
            assert float((np.array([v.x, v.y]) - a) @ left) == pytest.approx(offset_m, abs=2e-4)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(polylines(rounded=True), st.floats(-0.3, 0.3).filter(lambda d: abs(d) > 0.02))
def test_offset_of_a_rounded_lane_is_concentric(
    map_tools: Tools, points: list[tuple[float, float, float | None]], offset_m: float
) -> None:
    """Every centreline sample of the offset lane lies |offset| from the reference lane, on
    the offset's side: the arcs r - offset (left turns) and r + offset (right) fit exactly."""
    mapgen = map_tools("mapgen")
    ref_path = [mapgen.V(x, y, r) for x, y, r in points]
    ref = _lane(ref_path, mapgen, "ref")
    assume(_self_clearance_m(ref.centreline) > 1.0)  # a curl-back would be nearer elsewhere
    off = _lane(mapgen.offset_path(ref_path, offset_m), mapgen, "off")
    signed = np.array([project_onto_polyline(ref.centreline, p)[0] for p in off.centreline[::7]])
    assert np.allclose(signed, offset_m, atol=2e-3)
