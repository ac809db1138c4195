"""Docking alone, judged by ground truth: seed 9's chair, the bench's placements, far chairs."""

from __future__ import annotations

import math
import random

import pytest

from harness.docking import PICKUP, DockingTrial, DockPlacement, bench_case
from harness.rides.chairs import grippable_models, placement_error
from protocol.robot import RobotSpec
from robot_agent.mission.outcomes import NeedsStaff
from sim.world import World

MODELS = grippable_models(RobotSpec())


def ride_placement(seed: int, model: str) -> DockPlacement:
    """The chair a ride of ``seed`` parks at its pickup (``RideWorld.place``: the model
    named, so its generator draws the placement error first)."""
    lateral, yaw, along = placement_error(random.Random(f"ride-world:{seed}"))
    return DockPlacement(model, -along, lateral, yaw)  # RideWorld moves it ``along`` back


def test_seed_9s_chair_seven_cm_and_ten_degrees_off_now_docks() -> None:
    # bench rides seed 9 failed here after four blind sideways tries: outside the ramp's
    # +-5 cm and +-8 deg capture on both counts
    placement = ride_placement(9, "bariatric-22")
    assert placement.lateral_m == pytest.approx(0.0719, abs=1e-4)
    assert math.degrees(placement.yaw_rad) == pytest.approx(10.44, abs=0.01)
    trial = DockingTrial(placement, seed=9, order_model="bariatric-22").run()
    assert trial.success and trial.towed, trial.reason
    assert trial.attempts <= 3 and "casters_missed" not in trial.outcomes
    seen = trial.sightings[0]
    assert abs(seen.lateral_m) < 0.01 and abs(math.degrees(seen.yaw_rad)) < 1.0
    assert seen.model_right


def test_bench_placements_stay_within_15_cm_and_10_degrees() -> None:
    cases = [bench_case(seed, MODELS)[0] for seed in range(300)]
    assert max(c.offset_m for c in cases) <= 0.15
    assert max(abs(c.yaw_rad) for c in cases) <= math.radians(10.0)
    assert {c.model for c in cases} == set(MODELS)
    far = [bench_case(seed, MODELS, far=True)[0] for seed in range(50)]
    assert min(abs(c.lateral_m) for c in far) >= 0.25


def test_a_far_chair_is_reported_with_its_measured_offset_and_docks_after_staff_move_it() -> None:
    placement = DockPlacement("standard-18", 0.02, -0.28, math.radians(3.0))
    trial = DockingTrial(placement, seed=4, order_model=None)
    moved: list[str] = []

    def staff(world: World, chair_id: str, notice: NeedsStaff) -> bool:
        moved.append(notice.code)
        near = DockPlacement("standard-18", 0.0, -0.03, 0.0).chair_pose(PICKUP)
        world.wheelchair(chair_id).pose = (near.x_m, near.y_m, near.yaw_rad)
        return True

    report = trial.run(staff)
    assert moved == ["chair_out_of_reach"]
    assert "cm to the patient's right" in report.blocked[0]
    first = report.sightings[0]
    assert first.measured_offset.y_m == pytest.approx(-0.28, abs=0.05)  # the pose estimate's 2 cm
    assert report.success and report.towed, report.reason
