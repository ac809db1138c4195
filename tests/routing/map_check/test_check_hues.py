"""Rule tape-hues: tapes in view of each other whose seen hues fall in each other's range."""

from __future__ import annotations

import pytest
from check_maps import lane, with_parts

from protocol.lighting import hue_clearance, hue_deg
from routing.map_check import check_map

ORANGE, YELLOW = [235, 120, 30], [235, 185, 20]
RED, PINK = [200, 30, 40], [220, 60, 150]


def _beside_blue(color: str, rgb: list[int], y: float = 2.1):  # type: ignore[no-untyped-def]
    """A second tape running beside the corridor's blue one, ``y - 2`` m from it."""
    return with_parts(lanes=[lane(f"{color}-side", color, rgb, [[5.0, y], [15.0, y]])])


def _pair(a: tuple[str, list[int]], b: tuple[str, list[int]], gap_m: float = 0.10):  # type: ignore[no-untyped-def]
    return with_parts(
        lanes=[
            lane(f"{a[0]}-x", a[0], a[1], [[5.0, 2.1], [15.0, 2.1]]),
            lane(f"{b[0]}-y", b[0], b[1], [[5.0, 2.1 + gap_m], [15.0, 2.1 + gap_m]]),
        ]
    )


def test_orange_beside_yellow_is_an_error_naming_both_lanes() -> None:
    # 19.7 deg apart nominally; under the harsh cast orange drifts to 36 deg, inside
    # yellow's 46 +- 16 deg
    assert hue_deg(YELLOW) - hue_deg(ORANGE) == pytest.approx(19.7, abs=0.1)
    report = check_map(_pair(("orange", ORANGE), ("yellow", YELLOW)))
    [problem] = [p for p in report.problems if p.rule == "tape-hues"]
    assert problem.severity == "error"
    assert problem.where.lanes == ("orange-x", "yellow-y")
    assert "lane 'orange-x'" in problem.message and "lane 'yellow-y'" in problem.message
    assert "under the harsh lighting orange shows hue" in problem.message
    assert "inside the +-16 deg the agent takes as yellow" in problem.message


def test_red_beside_pink_is_a_warning() -> None:
    clearance = hue_clearance(tuple(RED), tuple(PINK), 16.0, 1.0)  # type: ignore[arg-type]
    assert 0.0 < clearance.clearance_deg < 5.0
    [problem] = [p for p in check_map(_pair(("red", RED), ("pink", PINK))).problems]
    assert (problem.rule, problem.severity) == ("tape-hues", "warning")
    assert f"only {clearance.clearance_deg:.1f} deg outside the +-16 deg" in problem.message


def test_close_hues_out_of_view_of_each_other_and_far_hues_pass() -> None:
    assert not check_map(_pair(("orange", ORANGE), ("yellow", YELLOW), gap_m=1.5)).problems
    assert not check_map(_beside_blue("red", RED)).problems  # blue and red: far apart hues
