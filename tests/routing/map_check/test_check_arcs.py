"""Rule arc-radius: an arc below the 0.4 m minimum is an error; below a stricter proven
radius, when one is given, a warning."""

from __future__ import annotations

import pytest
from check_maps import NORTH, lane, station, with_parts

from routing.map_check import CheckLimits, check_map


def _turning_north(radius_m: float):  # type: ignore[no-untyped-def]
    """A green tape east along y = 6, turning north at (12, 6) with ``radius_m``."""
    path = [[1.0, 6.0], {"x": 12.0, "y": 6.0, "arc_radius_m": radius_m}, [12.0, 9.5]]
    return with_parts(
        lanes=[lane("green-ward", "green", [20, 150, 70], path)],
        stations=[station("ward", "charger", "green-ward", 12.0, 8.5, NORTH)],
    )


@pytest.mark.parametrize(
    ("radius_m", "severity", "words"),
    [
        (0.3, "error", "radius 0.30 m, tighter than 0.40 m, the tightest arc the agent is meant"),
        (
            0.8,
            "warning",
            "radius 0.80 m, tighter than 1.25 m, the tightest arc the agent is proven",
        ),
    ],
)
def test_a_tight_arc_names_its_lane_and_corner(radius_m: float, severity: str, words: str) -> None:
    report = check_map(_turning_north(radius_m), limits=CheckLimits(proven_arc_radius_m=1.25))
    [problem] = [p for p in report.problems if p.rule == "arc-radius"]
    assert problem.severity == severity
    assert problem.message.startswith("lane 'green-ward' path[1] at (12.00, 6.00) is rounded")
    assert words in problem.message
    assert problem.where.lanes == ("green-ward",) and problem.where.point == (12.0, 6.0)


def test_an_arc_at_the_proven_radius_passes_and_the_minimum_is_a_parameter() -> None:
    assert not [p for p in check_map(_turning_north(1.25)).problems if p.rule == "arc-radius"]
    relaxed = check_map(_turning_north(0.8), limits=CheckLimits(proven_arc_radius_m=0.8))
    assert not [p for p in relaxed.problems if p.rule == "arc-radius"]


def test_by_default_the_agent_is_proven_down_to_the_minimum_of_0_4_m() -> None:
    assert not [p for p in check_map(_turning_north(0.4)).problems if p.rule == "arc-radius"]
    [problem] = [p for p in check_map(_turning_north(0.39)).problems if p.rule == "arc-radius"]
    assert problem.severity == "error"
    assert "radius 0.39 m, tighter than 0.40 m" in problem.message
