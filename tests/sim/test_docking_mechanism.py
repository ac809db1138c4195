"""Docking outcomes: engaged, casters missed, end of travel without load, asymmetric load."""

from __future__ import annotations

import math
import statistics

import pytest
from kinematic_world import (
    chair_pose_behind,
    corridor_map,
    drive,
    expand_until_loaded,
    reverse_onto,
    stop,
)

from protocol.geometry import Pose2D
from sim.docking import DockFault, DockOutcome, caster_geometry
from sim.hardware import SimHardware
from sim.towing import Undocked
from sim.world import World

ROBOT_POSE = Pose2D(10.0, 6.0, 0.0)


def attempt(
    model: str = "standard-18",
    *,
    lateral_m: float = 0.0,
    yaw_rad: float = 0.0,
    brakes_on: bool = False,
    seed: int = 0,
) -> tuple[World, list[DockOutcome]]:
    """Reverse onto a chair placed 10 cm behind docked, then expand like the agent does."""
    world = World(corridor_map(), seed=seed)
    world.add_robot("r1", ROBOT_POSE)
    pose = chair_pose_behind(ROBOT_POSE, model, gap_m=0.10, lateral_m=lateral_m, yaw_rad=yaw_rad)
    world.place_wheelchair(model, pose, brakes_on=brakes_on)
    if reverse_onto(world, "r1"):
        expand_until_loaded(world, "r1")
    return world, [e for e in world.events if isinstance(e, DockOutcome)]


@pytest.mark.parametrize("model", ["standard-18", "transport-compact", "bariatric-22"])
def test_aligned_chair_engages(model: str) -> None:
    world, outcomes = attempt(model)
    assert [o.outcome for o in outcomes] == ["engaged"], outcomes
    dock = SimHardware(world, "r1").read_dock()
    assert dock.stopper_closed and not dock.expander_end_of_travel
    threshold = world.spec.dock.load_threshold_n
    assert threshold - 10 < outcomes[0].left_load_n < threshold + 25
    assert abs(outcomes[0].left_load_n - outcomes[0].right_load_n) < 20
    assert world.truth.towed_chair("r1") == "chair-1"
    assert world.robot("r1").dock.outcome(world.t_s).outcome == "engaged"


@pytest.mark.parametrize(("lateral_m", "side"), [(0.08, "left"), (-0.07, "right")])
def test_lateral_offset_beyond_tolerance_misses_the_ramp(lateral_m: float, side: str) -> None:
    world, outcomes = attempt(lateral_m=lateral_m)
    assert [o.outcome for o in outcomes] == ["casters_missed"], outcomes
    excess = abs(lateral_m) - world.spec.dock.ramp_capture_lateral_m
    assert outcomes[0].reason.startswith(f"{side} caster lands {excess:.3f} m outside")
    assert not SimHardware(world, "r1").read_dock().stopper_closed
    assert world.truth.towed_chair("r1") is None
    assert world.robot("r1").dock.outcome(world.t_s).outcome == "casters_missed"


def test_yawed_chair_misses_and_names_the_leading_caster() -> None:
    _, outcomes = attempt(yaw_rad=math.radians(12.0))
    assert [o.outcome for o in outcomes] == ["casters_missed"]
    # yawed CCW: the right caster swings back toward the robot and meets the ramp first
    assert "yawed +12.0 deg" in outcomes[0].reason and "the right caster" in outcomes[0].reason


def test_too_wide_casters_reach_end_of_travel_without_load() -> None:
    world, outcomes = attempt("extra-wide-26")
    assert [o.outcome for o in outcomes] == ["end_of_travel_without_load"], outcomes
    assert outcomes[0].left_load_n == 0.0 and outcomes[0].right_load_n == 0.0
    assert "pad span 0.560 m" in outcomes[0].reason
    assert "caster inner faces are 0.57" in outcomes[0].reason
    assert SimHardware(world, "r1").read_dock().expander_end_of_travel
    assert world.truth.towed_chair("r1") is None


def test_offset_chair_with_brakes_on_ends_asymmetric() -> None:
    _, outcomes = attempt(lateral_m=0.03, brakes_on=True)
    assert [o.outcome for o in outcomes] == ["asymmetric_load"], outcomes
    o = outcomes[0]
    assert o.right_load_n - o.left_load_n > 60.0  # chair sits left: the right pad loads first
    assert "exceeds 60 N" in o.reason


def test_offset_free_rolling_chair_centres_on_the_pads_and_engages() -> None:
    world, outcomes = attempt(lateral_m=0.03)
    assert [o.outcome for o in outcomes] == ["engaged"], outcomes
    chair = world.wheelchair("chair-1")
    # the imbalance swung the front until it was within the breakaway force
    assert abs(outcomes[0].left_load_n - outcomes[0].right_load_n) <= (
        chair.lateral_breakaway_n() + 1e-6
    )
    geo = caster_geometry(world.robot("r1").body.pose, chair)
    assert abs(geo.mid_y_m) < 0.005  # the casters now sit centred between the pads
    assert geo.yaw_rad == pytest.approx(-0.03 / chair.true_model.caster_offset_m, abs=0.01)
    assert world.truth.towed_chair("r1") == "chair-1"


def test_expanding_before_the_stopper_closes_finds_no_casters() -> None:
    world = World(corridor_map())
    world.add_robot("r1", ROBOT_POSE)
    # casters 3 cm short of the stopper: on the deck, out of the pads' reach
    world.place_wheelchair("standard-18", chair_pose_behind(ROBOT_POSE, "standard-18", gap_m=0.03))
    world.step()
    expand_until_loaded(world, "r1")
    outcome = [e for e in world.events if isinstance(e, DockOutcome)][-1]
    assert outcome.outcome == "end_of_travel_without_load"
    assert "the stopper is open" in outcome.reason


def test_undocking_retracts_first_then_drives_away_cleanly() -> None:
    world, _ = attempt()
    hw = SimHardware(world, "r1")
    hw.command_expander("retract")
    world.run(1.5)
    assert hw.read_dock().expander_position_m == 0.0
    undocked = [e for e in world.events if isinstance(e, Undocked)]
    assert len(undocked) == 1 and undocked[0].chair_id == "chair-1"
    chair_at = world.truth.chair_pose("chair-1")
    drive(world, "r1", (0.3, 0.0, 0.0), 2.0)
    assert world.truth.chair_pose("chair-1") == chair_at
    assert not any(isinstance(e, DockFault) for e in world.events)
    assert not hw.read_dock().stopper_closed


def test_driving_away_with_the_expander_out_is_a_fault() -> None:
    world, _ = attempt("extra-wide-26")  # pads at end of travel, nothing gripped
    drive(world, "r1", (0.3, 0.0, 0.0), 1.5)
    faults = [e for e in world.events if isinstance(e, DockFault)]
    assert len(faults) == 1 and "drove away with the Expander 0.150 m out" in faults[0].reason


def test_reversing_with_the_pads_out_strikes_them() -> None:
    world = World(corridor_map())
    world.add_robot("r1", ROBOT_POSE)
    world.place_wheelchair("standard-18", chair_pose_behind(ROBOT_POSE, "standard-18", gap_m=0.1))
    hw = SimHardware(world, "r1")
    hw.command_expander("expand")
    world.run(0.5)
    hw.command_expander("hold")
    assert not reverse_onto(world, "r1", max_s=2.0)
    outcome = [e for e in world.events if isinstance(e, DockOutcome)][-1]
    assert outcome.outcome == "casters_missed" and "Expander not retracted" in outcome.reason


def test_expander_stalls_and_load_cells_are_noisy() -> None:
    world = World(corridor_map())
    world.add_robot("r1", ROBOT_POSE)
    world.place_wheelchair("standard-18", chair_pose_behind(ROBOT_POSE, "standard-18", gap_m=0.1))
    assert reverse_onto(world, "r1")
    hw = SimHardware(world, "r1")
    hw.command_expander("expand")  # and never hold: the actuator stalls
    world.run(3.0)
    dock = world.robot("r1").dock
    assert dock.left_load_n + dock.right_load_n == pytest.approx(800.0, abs=25.0)
    errors = []
    for _ in range(400):
        world.step()
        errors.append(hw.read_dock().left_load_n - dock.left_load_n)
    assert statistics.pstdev(errors) == pytest.approx(world.spec.dock.load_cell_noise_n, rel=0.2)
    assert abs(statistics.mean(errors)) < 1.0
    # the stall ended the expansion: judged once, gripping hard; holding adds no verdict
    stop(world, "r1", 0.1)
    hw.command_expander("hold")
    world.step()
    outcomes = [e for e in world.events if isinstance(e, DockOutcome)]
    assert [o.outcome for o in outcomes] == ["engaged"]
    assert outcomes[0].left_load_n > 350.0 and outcomes[0].right_load_n > 350.0


def test_unknown_expander_command_is_refused_with_the_choices() -> None:
    world = World(corridor_map())
    world.add_robot("r1", ROBOT_POSE)
    with pytest.raises(ValueError, match="unknown command 'open'; use one of expand, retract"):
        SimHardware(world, "r1").command_expander("open")  # type: ignore[arg-type]
