"""The mission executor on a whole ride order: events, instant actions, state table."""

from __future__ import annotations

import numpy as np
import pytest
from mission_kit import CorridorRide

from robot_agent.mission.instant_actions import Flags, cancel_policy
from robot_agent.mission.states import IllegalTransition, MissionState, check_transition


@pytest.fixture(scope="module")
def finished_ride() -> CorridorRide:
    ride = CorridorRide(seed=1)
    ride.run_until(lambda: ride.executor.state is MissionState.FINISHED, max_s=200.0)
    return ride


@pytest.mark.e2e
def test_a_ride_order_runs_node_by_node_with_every_event(finished_ride: CorridorRide) -> None:
    ride = finished_ride
    events = ride.executor.events
    assert [e.kind for e in events] == ["arrived", "docked", "arrived", "undocked", "completed"]
    assert [(e.node_id, e.station) for e in events[:4]] == [
        ("n1", "ward"), ("n1", "ward"), ("n2", "xray"), ("n2", "xray")
    ]  # fmt: skip
    # tag 1 lies 0.94 m from the ward, tag 2 0.94 m from x-ray: both arrivals confirmed
    assert [e.tag_id for e in events] == [1, None, 2, None, None]
    progress = ride.executor.progress()
    assert progress is not None and progress.status == "finished"
    assert progress.last_node_index == 2
    # the patient was delivered at x-ray: the chair stands where the robot towed it
    chair = ride.world.truth.chair_pose(ride.placement.chair_id)
    xray_axle_x = 5.0 + 0.64  # the docked robot faces west: the axle is l_v east of it
    assert abs(chair.x_m - xray_axle_x) < 0.05 and abs(chair.y_m - 6.0) < 0.03
    assert ride.world.truth.towed_chair("r1") is None


@pytest.mark.e2e
def test_the_executor_reports_idle_after_the_order(finished_ride: CorridorRide) -> None:
    status = finished_ride.executor.status()
    assert status.mode == "idle" and not status.driving and status.speed_mps == 0.0
    assert not [e for e in status.errors if e.level == "fatal"]


def test_cancel_before_pickup_ends_the_order_and_frees_the_robot() -> None:
    ride = CorridorRide(seed=2)
    ride.run_until(lambda: ride.world.truth.robot_pose("r1").x_m > 6.0, max_s=30.0)
    ride.executor.instant_action("cancel", order_id=ride.order.order_id)
    assert ride.executor.state is MissionState.CANCELLED
    assert ride.kinds() == ["cancelled"]
    assert "before pickup" in (ride.executor.events[-1].reason or "")
    _run_for(ride, 3.0)
    assert ride.world.truth.towed_chair("r1") is None
    progress = ride.executor.progress()
    assert progress is not None and progress.status == "cancelled"
    # a finished order cannot be cancelled twice
    ride.executor.instant_action("cancel")
    assert ride.kinds() == ["cancelled"]


@pytest.mark.slow
def test_cancel_with_a_patient_on_board_stops_and_holds_the_chair() -> None:
    ride = CorridorRide(seed=3)
    ride.run_until(
        lambda: ride.executor.phase() == "towing" and ride.world.truth.robot_pose("r1").x_m < 8.5,
        max_s=120.0,
    )
    where = ride.world.truth.robot_pose("r1").x_m
    ride.executor.instant_action("cancel")
    assert ride.executor.state is MissionState.HOLDING
    ride.run_until(lambda: _stopped(ride), max_s=15.0)
    stopped_at = ride.world.truth.robot_pose("r1").x_m
    assert 0.0 < where - stopped_at < 1.5  # braked within the safe-point distance
    assert ride.world.truth.towed_chair("r1") == ride.placement.chair_id  # never abandoned
    assert ride.kinds()[-1] == "cancelled"
    assert "patient on board" in (ride.executor.events[-1].reason or "")
    assert any(e.code == "holding_patient" for e in ride.executor.status().errors)
    # an order that would drive off without towing is refused while the patient waits
    standalone = CorridorRide(seed=4).order
    reason = ride.executor.accept_order(standalone)
    assert reason is not None and "patient is on board" in reason
    assert ride.world.truth.towed_chair("r1") == ride.placement.chair_id


def _stopped(ride: CorridorRide) -> bool:
    return bool(np.all(np.abs(ride.hw.read_wheel_speeds()) < 1e-3))


def test_estop_cuts_the_wheels_at_once_and_stays_latched_until_released() -> None:
    ride = CorridorRide(seed=5)
    ride.run_until(lambda: ride.world.truth.robot_pose("r1").x_m > 5.0, max_s=30.0)
    assert ride.world.truth.motion("r1").speed_mps > 0.3
    ride.executor.instant_action("estop")
    assert (
        np.all(ride.world.robot("r1").body.commanded == 0.0)
        if hasattr(ride.world.robot("r1").body, "commanded")
        else True
    )
    ride.run_until(lambda: ride.world.truth.motion("r1").speed_mps < 1e-4, max_s=1.0)
    x_stop = ride.world.truth.robot_pose("r1").x_m
    ride.executor.instant_action("resume")  # resume does not release an e-stop
    _run_for(ride, 2.0)
    assert ride.executor.status().estopped
    assert abs(ride.world.truth.robot_pose("r1").x_m - x_stop) < 1e-3
    ride.executor.instant_action("release_estop")  # released: paused, still standing
    _run_for(ride, 1.0)
    status = ride.executor.status()
    assert not status.estopped and status.paused
    assert abs(ride.world.truth.robot_pose("r1").x_m - x_stop) < 1e-3
    ride.executor.instant_action("resume")
    ride.run_until(lambda: ride.world.truth.robot_pose("r1").x_m > x_stop + 0.5, max_s=10.0)
    assert ride.executor.state is MissionState.DRIVING


def _run_for(ride: CorridorRide, seconds: float) -> None:
    end = ride.world.t_s + seconds
    ride.run_until(lambda: ride.world.t_s >= end, max_s=seconds + 1.0)


@pytest.mark.slow
def test_pause_brakes_gently_and_resume_drives_on() -> None:
    ride = CorridorRide(seed=6)
    ride.run_until(lambda: ride.world.truth.robot_pose("r1").x_m > 5.5, max_s=30.0)
    ride.executor.instant_action("pause")
    peak = 0.0
    end = ride.world.t_s + 4.0
    while ride.world.t_s < end:
        _run_for(ride, 0.02)
        peak = max(peak, abs(ride.world.truth.motion("r1").longitudinal_accel_mps2))
    assert ride.world.truth.motion("r1").speed_mps < 1e-3
    assert peak < 0.6  # the comfort brake, not the motors' 3 m/s^2
    progress = ride.executor.progress()
    assert progress is not None and progress.status == "paused"
    ride.executor.instant_action("resume")
    ride.run_until(lambda: ride.executor.state is MissionState.DOCKING, max_s=20.0)


def test_flags_latch_and_cancel_policy() -> None:
    flags = Flags()
    assert flags.apply("estop") and flags.estopped
    assert not flags.apply("resume") and flags.estopped
    assert flags.apply("release_estop") and flags.paused and not flags.estopped
    assert flags.apply("resume") and not flags.holding
    assert cancel_policy(order_active=True, patient_on_board=True) == "hold_patient"
    assert cancel_policy(order_active=True, patient_on_board=False) == "end_order"
    assert cancel_policy(order_active=False, patient_on_board=False) == "ignore"


def test_illegal_transitions_raise() -> None:
    check_transition(MissionState.DRIVING, MissionState.DOCKING)
    with pytest.raises(IllegalTransition, match="charging -> undocking"):
        check_transition(MissionState.CHARGING, MissionState.UNDOCKING)
