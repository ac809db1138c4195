"""The docking sequence against SimHardware: attempts, realignment, search, failures.

The pads' judgement (off centre, asymmetric, end of travel) and the blind lateral
search are tested with ``BLIND`` settings, backing on along the station's pose: the
outcomes then follow from the placement alone. The measured docking (face the
chair, fit it, back on along it; hold for staff when it is out of reach) follows.
"""

from __future__ import annotations

import math
import re

import pytest
from mission_kit import (
    STATION,
    chair_pose,
    control_loop,
    dock_at_station,
    docking_at_station,
    raw_robot_pose,
    run_docking,
)

from protocol.geometry import Pose2D, wrap_angle
from robot_agent.mission.context import motion_context
from robot_agent.mission.dock_estimates import search_offset_m
from robot_agent.mission.dock_types import DockPhase
from robot_agent.mission.outcomes import Failed, NeedsStaff
from robot_agent.mission.settings import MissionSettings
from robot_agent.mission.undocking import UndockingSequence, UndockPhase
from sim.docking import DockFault, DockOutcome
from sim.towing import Undocked

BLIND = MissionSettings(dock_measure_chair=False)


def sim_outcomes(world) -> list[str]:  # type: ignore[no-untyped-def]
    return [e.outcome for e in world.events if isinstance(e, DockOutcome)]


def relative_chair(world) -> Pose2D:  # type: ignore[no-untyped-def]
    """The robot seen from the chair's W frame (true poses)."""
    return world.truth.chair_pose("chair-1").inverse().compose(world.truth.robot_pose("r1"))


def test_aligned_chair_docks_in_one_attempt() -> None:
    world, _, seq = dock_at_station("standard-18", order_model="standard-18", settings=BLIND)
    assert seq.result is not None and seq.result.success, seq.result
    assert [a.outcome for a in seq.attempts] == ["engaged"]
    assert sim_outcomes(world) == ["engaged"]
    assert world.truth.towed_chair("r1") == "chair-1"
    rel = relative_chair(world)
    assert abs(rel.x_m - 0.64) < 0.01  # robot centre at l_v ahead of the main axle
    assert abs(rel.y_m) < 0.01 and abs(rel.yaw_rad) < math.radians(3.0)
    assert seq.result.reason.startswith("docked after 1 attempt:")


def test_chair_four_cm_off_is_realigned_until_it_sits_centred() -> None:
    world, _, seq = dock_at_station("standard-18", lateral_m=0.04, settings=BLIND)
    assert seq.result is not None and seq.result.success, seq.result.reason
    outcomes = [a.outcome for a in seq.attempts]
    assert outcomes[0] == "off_centre" and outcomes[-1] == "engaged", outcomes
    assert "casters met the pads +" in seq.attempts[0].reason  # it knew the chair sat left
    # the retry aimed at the chair as the pads had left it, so towing starts parallel
    assert abs(relative_chair(world).yaw_rad) < math.radians(2.0)
    assert world.truth.towed_chair("r1") == "chair-1"


def test_braked_chair_four_cm_off_fails_with_the_asymmetry_and_a_hint() -> None:
    world, hw, seq = dock_at_station("standard-18", lateral_m=0.04, brakes_on=True, settings=BLIND)
    assert seq.result is not None and not seq.result.success
    assert [a.outcome for a in seq.attempts] == ["asymmetric_load", "asymmetric_load"]
    assert "asymmetric load: left pad" in seq.result.reason
    assert seq.result.reason.endswith("release its parking brakes")
    assert sim_outcomes(world) == ["asymmetric_load", "asymmetric_load"]
    control_loop(world, lambda dt: hw.read_dock().expander_position_m < 0.002, max_s=world.t_s + 10)
    assert world.truth.towed_chair("r1") is None  # pads retracted: the chair is free again


def test_casters_missed_are_found_by_the_lateral_search_and_retries_are_counted() -> None:
    world, _, seq = dock_at_station("standard-18", lateral_m=-0.07, settings=BLIND)
    assert seq.result is not None and seq.result.success, seq.result.reason
    outcomes = [a.outcome for a in seq.attempts]
    assert outcomes[0] == "casters_missed" and outcomes[-1] == "engaged"
    assert 2 <= len(outcomes) <= MissionSettings().dock_max_attempts
    assert [round(a.lateral_offset_m, 3) for a in seq.attempts[:2]] == [0.0, 0.04]
    assert "casters_missed" in sim_outcomes(world)
    assert seq.result.reason.startswith(f"docked after {len(outcomes)} attempts:")


def test_extra_wide_chair_fails_with_end_of_travel_without_load_and_no_retry() -> None:
    world, _, seq = dock_at_station("extra-wide-26", settings=BLIND)
    assert seq.result is not None and not seq.result.success
    assert [a.outcome for a in seq.attempts] == ["end_of_travel_without_load"]
    assert "end of travel without load" in seq.result.reason
    assert "full span 0.560 m" in seq.result.reason
    assert sim_outcomes(world) == ["end_of_travel_without_load"]
    assert world.truth.towed_chair("r1") is None


def test_a_chair_that_always_misses_fails_after_the_attempt_limit() -> None:
    settings = MissionSettings(dock_max_attempts=3, dock_measure_chair=False)
    _, _, seq = dock_at_station("standard-18", yaw_rad=math.radians(12.0), settings=settings)
    assert seq.result is not None and not seq.result.success
    assert [a.outcome for a in seq.attempts] == ["casters_missed"] * 3
    assert seq.result.reason.startswith("docking failed after 3 attempts: #1 at +0.0 cm: casters")
    assert "#3 at -4.0 cm" in seq.result.reason


def test_unnamed_model_is_identified_from_the_pad_span() -> None:
    _, _, seq = dock_at_station("bariatric-22", order_model=None, settings=BLIND)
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
    world, _, seq = dock_at_station(
        "standard-18", lateral_m=0.04, order_model="standard-18", settings=BLIND
    )
    assert seq.result is not None and seq.result.success, seq.result.reason
    first = seq.attempts[0]
    assert first.outcome == "off_centre" and "the right pad touched first" in first.reason
    assert abs(seq.attempts[1].lateral_offset_m - 0.04) < 0.025  # moved toward the chair
    assert abs(relative_chair(world).yaw_rad) < math.radians(1.0)  # never swung crooked


def test_a_braked_chair_still_fails_with_the_brakes_hint_after_realigning() -> None:
    # centred within millimetres is not enough: a chair that cannot slide ends uneven
    world, hw, seq = dock_at_station(
        "standard-18", lateral_m=0.04, brakes_on=True, order_model="standard-18", settings=BLIND
    )
    assert seq.result is not None and not seq.result.success
    control_loop(world, lambda dt: hw.read_dock().expander_position_m < 0.002, max_s=world.t_s + 10)
    outcomes = [a.outcome for a in seq.attempts]
    assert outcomes == ["off_centre", "asymmetric_load", "asymmetric_load"], outcomes
    assert abs(seq.attempts[-1].lateral_offset_m - 0.04) < 0.015  # it did find the chair
    assert seq.result.reason.endswith("release its parking brakes")
    assert world.truth.towed_chair("r1") is None


# --- measuring the chair first ------------------------------------------------------------


def measured_offset_cm(reason: str) -> tuple[float, str]:
    """The lateral offset staff are told, in cm, and the side."""
    found = re.search(r"casters stand (\d+\.\d) cm to the patient's (left|right)", reason)
    assert found is not None, reason
    return float(found.group(1)), found.group(2)


def test_the_robot_faces_the_chair_measures_it_and_backs_on_along_its_line() -> None:
    # 12 cm and 8 deg off: a blind approach along the station's pose misses the ramp
    world, _, seq = dock_at_station("standard-18", lateral_m=0.12, yaw_rad=math.radians(8.0))
    assert seq.result is not None and seq.result.success, seq.result.reason
    outcomes = [a.outcome for a in seq.attempts]
    assert "casters_missed" not in outcomes and len(outcomes) <= 3, outcomes
    seen = seq.sightings[0]
    assert abs(wrap_angle(seen.robot_pose.yaw_rad - math.pi)) < math.radians(3.0)  # faced it
    assert seen.offset.y_m == pytest.approx(0.12, abs=0.02)
    assert math.degrees(seen.offset.yaw_rad) == pytest.approx(8.0, abs=1.0)
    assert world.truth.towed_chair("r1") == "chair-1"
    assert abs(relative_chair(world).yaw_rad) < math.radians(3.0)  # parallel to the chair


def test_the_casters_spacing_names_an_unnamed_model_before_backing_on() -> None:
    _, _, seq = dock_at_station("bariatric-22", lateral_m=-0.05, order_model=None)
    assert seq.result is not None and seq.result.success, seq.result.reason
    assert seq.sightings[0].fit.model.name == "bariatric-22"
    assert seq.result.model is not None and seq.result.model.name == "bariatric-22"


def test_a_chair_moved_after_it_was_measured_is_missed_then_measured_again() -> None:
    world, hw, seq = docking_at_station("standard-18", order_model="standard-18")
    run_docking(world, hw, seq, until=lambda _: seq.phase is DockPhase.ALIGN)
    world.wheelchair("chair-1").shift(0.0, 0.09)  # someone nudged it 9 cm while it turned
    run_docking(world, hw, seq)
    assert seq.result is not None and seq.result.success, seq.result.reason
    assert seq.attempts[0].outcome == "casters_missed"
    assert len(seq.sightings) == 2  # no blind offsets: it looked again
    assert seq.sightings[1].offset.y_m == pytest.approx(0.09, abs=0.02)


def hold_for(world, hw, seq, seconds: float) -> None:  # type: ignore[no-untyped-def]
    """Tick the docking for ``seconds``: nothing may come of it."""

    def step(dt_s: float) -> bool:
        assert seq.step(raw_robot_pose(hw, world), dt_s) is None
        return False

    with pytest.raises(AssertionError, match="not done after"):
        control_loop(world, step, max_s=world.t_s + seconds)


def move_chair(world, lateral_m: float) -> None:  # type: ignore[no-untyped-def]
    """Staff push the chair back to ``lateral_m`` off the marks."""
    pose = chair_pose(STATION, "standard-18", lateral_m=lateral_m)
    world.wheelchair("chair-1").pose = (pose.x_m, pose.y_m, pose.yaw_rad)


def test_a_chair_25_cm_off_is_reported_with_its_offset_and_docks_once_staff_move_it() -> None:
    world, hw, seq = docking_at_station("standard-18", lateral_m=0.25, order_model="standard-18")
    notice = run_docking(world, hw, seq, until=lambda out: isinstance(out, NeedsStaff))
    assert isinstance(notice, NeedsStaff) and notice.code == "chair_out_of_reach"
    cm, side = measured_offset_cm(notice.reason)
    assert side == "left" and cm == pytest.approx(25.0, abs=2.0)
    assert notice.reason.endswith("move it onto the marks, then retry docking")
    waiting = world.truth.robot_pose("r1")
    hold_for(world, hw, seq, 60.0)  # a minute: the robot holds where it is
    assert seq.phase is DockPhase.BLOCKED and seq.blocked == notice
    assert world.truth.robot_pose("r1").distance_to(waiting) < 0.001
    move_chair(world, 0.03)
    assert seq.retry() and not seq.retry()  # once: it is measuring again, not waiting
    run_docking(world, hw, seq)
    assert seq.result is not None and seq.result.success, seq.result.reason
    assert seq.sightings[-1].offset.y_m == pytest.approx(0.03, abs=0.02)
    assert world.truth.towed_chair("r1") == "chair-1"


def test_a_chair_nobody_moves_fails_after_the_time_limit_with_the_reason() -> None:
    settings = MissionSettings(dock_help_timeout_s=20.0)
    world, hw, seq = docking_at_station("standard-18", lateral_m=-0.3, settings=settings)
    outcome = run_docking(world, hw, seq)
    assert isinstance(outcome, Failed) and outcome.kind == "dock_failed"
    assert outcome.reason.startswith("docking failed: chair out of reach: its casters stand")
    assert "to the patient's right" in outcome.reason
    assert outcome.reason.endswith("then retry docking; no retry within 20 s")
    assert seq.attempts == []  # it never backed onto a chair it could not reach
    assert world.truth.towed_chair("r1") is None


def test_no_chair_at_the_pickup_is_reported_as_not_found() -> None:
    world, hw, seq = docking_at_station(None)
    notice = run_docking(world, hw, seq, until=lambda out: isinstance(out, NeedsStaff))
    assert isinstance(notice, NeedsStaff) and notice.code == "chair_not_found"
    assert notice.reason.startswith("no wheelchair found at the pickup: no caster pair in view")
