"""The docking sequence against SimHardware: attempts, realignment, search, failures."""

from __future__ import annotations

import math

from mission_kit import STATION, control_loop, dock_at_station, raw_robot_pose

from protocol.geometry import Pose2D
from robot_agent.mission.context import motion_context
from robot_agent.mission.dock_estimates import search_offset_m
from robot_agent.mission.settings import MissionSettings
from robot_agent.mission.undocking import UndockingSequence, UndockPhase
from sim.docking import DockFault, DockOutcome
from sim.towing import Undocked


def sim_outcomes(world) -> list[str]:  # type: ignore[no-untyped-def]
    return [e.outcome for e in world.events if isinstance(e, DockOutcome)]


def relative_chair(world) -> Pose2D:  # type: ignore[no-untyped-def]
    """The robot seen from the chair's W frame (true poses)."""
    return world.truth.chair_pose("chair-1").inverse().compose(world.truth.robot_pose("r1"))


def test_aligned_chair_docks_in_one_attempt() -> None:
    world, _, seq = dock_at_station("standard-18", order_model="standard-18")
    assert seq.result is not None and seq.result.success, seq.result
    assert [a.outcome for a in seq.attempts] == ["engaged"]
    assert sim_outcomes(world) == ["engaged"]
    assert world.truth.towed_chair("r1") == "chair-1"
    rel = relative_chair(world)
    assert abs(rel.x_m - 0.64) < 0.01  # robot centre at l_v ahead of the main axle
    assert abs(rel.y_m) < 0.01 and abs(rel.yaw_rad) < math.radians(3.0)
    assert seq.result.reason.startswith("docked after 1 attempt:")


def test_chair_four_cm_off_is_realigned_until_it_sits_centred() -> None:
    world, _, seq = dock_at_station("standard-18", lateral_m=0.04)
    assert seq.result is not None and seq.result.success, seq.result.reason
    outcomes = [a.outcome for a in seq.attempts]
    assert outcomes[0] == "off_centre" and outcomes[-1] == "engaged", outcomes
    assert "casters met the pads +" in seq.attempts[0].reason  # it knew the chair sat left
    # the retry aimed at the chair as the pads had left it, so towing starts parallel
    assert abs(relative_chair(world).yaw_rad) < math.radians(2.0)
    assert world.truth.towed_chair("r1") == "chair-1"


def test_braked_chair_four_cm_off_fails_with_the_asymmetry_and_a_hint() -> None:
    world, hw, seq = dock_at_station("standard-18", lateral_m=0.04, brakes_on=True)
    assert seq.result is not None and not seq.result.success
    assert [a.outcome for a in seq.attempts] == ["asymmetric_load", "asymmetric_load"]
    assert "asymmetric load: left pad" in seq.result.reason
    assert seq.result.reason.endswith("release its parking brakes")
    assert sim_outcomes(world) == ["asymmetric_load", "asymmetric_load"]
    control_loop(world, lambda dt: hw.read_dock().expander_position_m < 0.002, max_s=world.t_s + 10)
    assert world.truth.towed_chair("r1") is None  # pads retracted: the chair is free again


def test_casters_missed_are_found_by_the_lateral_search_and_retries_are_counted() -> None:
    world, _, seq = dock_at_station("standard-18", lateral_m=-0.07)
    assert seq.result is not None and seq.result.success, seq.result.reason
    outcomes = [a.outcome for a in seq.attempts]
    assert outcomes[0] == "casters_missed" and outcomes[-1] == "engaged"
    assert 2 <= len(outcomes) <= MissionSettings().dock_max_attempts
    assert [round(a.lateral_offset_m, 3) for a in seq.attempts[:2]] == [0.0, 0.04]
    assert "casters_missed" in sim_outcomes(world)
    assert seq.result.reason.startswith(f"docked after {len(outcomes)} attempts:")


def test_extra_wide_chair_fails_with_end_of_travel_without_load_and_no_retry() -> None:
    world, _, seq = dock_at_station("extra-wide-26")
    assert seq.result is not None and not seq.result.success
    assert [a.outcome for a in seq.attempts] == ["end_of_travel_without_load"]
    assert "end of travel without load" in seq.result.reason
    assert "full span 0.560 m" in seq.result.reason
    assert sim_outcomes(world) == ["end_of_travel_without_load"]
    assert world.truth.towed_chair("r1") is None


def test_a_chair_that_always_misses_fails_after_the_attempt_limit() -> None:
    settings = MissionSettings(dock_max_attempts=3)
    _, _, seq = dock_at_station("standard-18", yaw_rad=math.radians(12.0), settings=settings)
    assert seq.result is not None and not seq.result.success
    assert [a.outcome for a in seq.attempts] == ["casters_missed"] * 3
    assert seq.result.reason.startswith("docking failed after 3 attempts: #1 at +0.0 cm: casters")
    assert "#3 at -4.0 cm" in seq.result.reason


def test_unnamed_model_is_identified_from_the_pad_span() -> None:
    _, _, seq = dock_at_station("bariatric-22", order_model=None)
    assert seq.result is not None and seq.result.success
    assert seq.result.model is not None and seq.result.model.name == "bariatric-22"
    assert seq.result.grip is not None
    assert abs(seq.result.grip.inner_spacing_m - (0.50 - 0.05)) < 0.01


def test_search_offsets_alternate_sides() -> None:
    assert [search_offset_m(i, 0.04) for i in range(5)] == [0.0, 0.04, -0.04, 0.08, -0.08]


def test_undocking_retracts_before_driving_away() -> None:
    world, hw, seq = dock_at_station("transport-compact")
    assert seq.result is not None and seq.result.success
    start = world.truth.robot_pose("r1")
    undock = UndockingSequence(motion_context(hw, world.spec))
    travel_when_moving: list[float] = []

    def step(dt_s: float) -> bool:
        before = world.truth.robot_pose("r1")
        undock.step(raw_robot_pose(hw, world), dt_s)
        if (
            world.truth.robot_pose("r1").distance_to(before) > 0
            or undock.phase is UndockPhase.DRIVE_AWAY
        ):
            travel_when_moving.append(hw.read_dock().expander_position_m)
        return undock.done

    control_loop(world, step, max_s=world.t_s + 30)
    assert undock.phase is UndockPhase.DONE, undock.reason
    assert max(travel_when_moving) <= 0.002  # never moved with the pads out
    assert not [e for e in world.events if isinstance(e, DockFault)]
    assert [e.chair_id for e in world.events if isinstance(e, Undocked)] == ["chair-1"]
    end = world.truth.robot_pose("r1")
    assert abs(start.inverse().compose(end).x_m - 0.5) < 0.03  # drove ahead, off the casters
    assert world.truth.towed_chair("r1") is None
    assert world.truth.chair_pose("chair-1").distance_to(end) > 0.9
    assert STATION.distance_to(start) < 0.02


def test_known_model_realigns_at_the_first_pad_contact_before_pushing_the_chair() -> None:
    world, _, seq = dock_at_station("standard-18", lateral_m=0.04, order_model="standard-18")
    assert seq.result is not None and seq.result.success, seq.result.reason
    first = seq.attempts[0]
    assert first.outcome == "off_centre" and "the right pad touched first" in first.reason
    assert abs(seq.attempts[1].lateral_offset_m - 0.04) < 0.025  # moved toward the chair
    assert abs(relative_chair(world).yaw_rad) < math.radians(1.0)  # never swung crooked


def test_a_braked_chair_still_fails_with_the_brakes_hint_after_realigning() -> None:
    # centred within millimetres is not enough: a chair that cannot slide ends uneven
    world, hw, seq = dock_at_station(
        "standard-18", lateral_m=0.04, brakes_on=True, order_model="standard-18"
    )
    assert seq.result is not None and not seq.result.success
    control_loop(world, lambda dt: hw.read_dock().expander_position_m < 0.002, max_s=world.t_s + 10)
    outcomes = [a.outcome for a in seq.attempts]
    assert outcomes == ["off_centre", "asymmetric_load", "asymmetric_load"], outcomes
    assert abs(seq.attempts[-1].lateral_offset_m - 0.04) < 0.015  # it did find the chair
    assert seq.result.reason.endswith("release its parking brakes")
    assert world.truth.towed_chair("r1") is None
