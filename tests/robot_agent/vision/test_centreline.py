"""Circle marching along the tape: same-colour junctions take the caller's branch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vision_scenes import Plan, hsv_bgr

from protocol.robot import CameraSpec
from robot_agent.vision.centreline import Branch
from robot_agent.vision.lane_mask import LaneColor
from robot_agent.vision.pipeline import LanePerception

GREEN = hsv_bgr(62)
STEM = np.array([[-0.2, 0.0], [1.6, 0.0]])  # straight ahead through the view
JUNCTION_X_M = 0.7


def _t_junction(sides: tuple[str, ...]) -> np.ndarray:
    plan = Plan().lane(STEM, GREEN)
    for side in sides:
        sign = 1.0 if side == "left" else -1.0
        plan.lane(np.array([[JUNCTION_X_M, 0.0], [JUNCTION_X_M, sign * 1.0]]), GREEN)
    return plan.render(noise=2.0)


@pytest.mark.parametrize(("branch", "sign"), [("left", 1.0), ("right", -1.0)])
def test_turning_branch_is_taken_and_rounded(branch: Branch, sign: float) -> None:
    obs = LanePerception(CameraSpec()).process(
        _t_junction(("left", "right")), LaneColor.named("green"), branch=branch
    )
    assert obs.junctions, "the crossing is reported"
    assert set(obs.junctions[0].branches) >= {"left", "right", "straight"}
    assert obs.junctions[0].taken == branch
    assert obs.corner is not None
    assert obs.corner.turn_rad == pytest.approx(sign * math.pi / 2)
    assert np.hypot(*(obs.corner.vertex - [JUNCTION_X_M, 0.0])) < 0.015


def test_straight_on_through_a_t_junction() -> None:
    obs = LanePerception(CameraSpec()).process(
        _t_junction(("left",)), LaneColor.named("green"), branch="straight"
    )
    assert obs.corner is None
    assert obs.junctions and obs.junctions[0].taken == "straight"
    assert "left" in obs.junctions[0].branches
    assert obs.centreline_c1[-1][0] > 1.0, "traced on past the junction"
    assert np.abs(obs.centreline_c1[:, 1]).max() < 0.006
    assert not obs.straight, "a junction in view does not release a frozen corner"


def test_missing_branch_falls_back_to_straight_on() -> None:
    obs = LanePerception(CameraSpec()).process(
        _t_junction(("left",)), LaneColor.named("green"), branch="right"
    )
    assert obs.corner is None
    assert obs.junctions[0].taken == "straight"


def test_a_gap_in_the_tape_is_bridged() -> None:
    plan = Plan()
    plan.lane(np.array([[-0.2, 0.0], [0.55, 0.0]]), GREEN)
    plan.lane(np.array([[0.68, 0.0], [1.6, 0.0]]), GREEN)  # 13 cm of worn-off tape
    obs = LanePerception(CameraSpec()).process(plan.render(), LaneColor.named("green"))
    assert obs.centreline_c1[-1][0] > 1.0
