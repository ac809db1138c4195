"""Reach in a ride: a chair out of reach holds the ride for staff (``dock_blocked``, a
warning, ``retry_docking``); one at the reach's edge is docked and delivered."""

from __future__ import annotations

import math

import pytest
from mission_kit import CorridorRide, chair_pose

from protocol.geometry import Pose2D
from robot_agent.mission.states import MissionState

WARD = Pose2D(10.0, 6.0, math.pi)  # the ride corridor's pickup, towing west


def park(ride: CorridorRide, lateral_m: float, yaw_deg: float = 0.0) -> None:
    """Staff leave (or push back) the ride's chair ``lateral_m`` off the floor marks."""
    pose = chair_pose(WARD, "standard-18", lateral_m=lateral_m, yaw_rad=math.radians(yaw_deg))
    ride.world.wheelchair(ride.placement.chair_id).pose = (pose.x_m, pose.y_m, pose.yaw_rad)


def run_for(ride: CorridorRide, seconds: float) -> None:
    end = ride.world.t_s + seconds
    ride.run_until(lambda: ride.world.t_s >= end, max_s=seconds + 1.0)


@pytest.mark.slow
def test_a_chair_out_of_reach_holds_the_ride_until_staff_retry_docking() -> None:
    ride = CorridorRide(seed=1, model="standard-18")
    park(ride, 0.25)
    ride.run_until(lambda: "dock_blocked" in ride.kinds(), max_s=120.0)
    event = next(e for e in ride.executor.events if e.kind == "dock_blocked")
    assert event.station == "ward" and event.reason is not None
    assert "chair out of reach: its casters stand 2" in event.reason  # 2x.x cm
    assert "cm to the patient's left" in event.reason
    errors = {e.code: e for e in ride.executor.status().errors}
    assert errors["chair_out_of_reach"].level == "warning"
    assert errors["chair_out_of_reach"].message == event.reason
    waiting = ride.world.truth.robot_pose("r1")
    run_for(ride, 30.0)
    assert ride.executor.state is MissionState.DOCKING and ride.executor.phase() == "docking"
    assert ride.world.truth.robot_pose("r1").distance_to(waiting) < 0.001  # held, no driving
    assert ride.kinds().count("dock_blocked") == 1
    park(ride, 0.02)
    ride.executor.instant_action("retry_docking")
    assert "chair_out_of_reach" not in {e.code for e in ride.executor.status().errors}
    ride.run_until(lambda: "docked" in ride.kinds(), max_s=120.0)
    assert ride.world.truth.towed_chair("r1") == ride.placement.chair_id
    assert ride.executor.state is MissionState.DRIVING  # towing on


def test_retry_docking_with_nothing_waiting_changes_nothing() -> None:
    ride = CorridorRide(seed=2)
    ride.executor.instant_action("retry_docking")
    assert ride.executor.state is MissionState.DRIVING
    assert ride.executor.status().errors == ()
    assert ride.kinds() == []


@pytest.mark.slow
# inside the reach (20 cm, 12 deg) by more than the depth measurement errs: 11.5 deg was
# measured as 12.1 deg on seed 3 once the approach changed by a rounding-level jerk fix
@pytest.mark.parametrize(("lateral_m", "yaw_deg"), [(0.19, 0.0), (-0.15, 10.0), (0.12, -10.5)])
def test_a_chair_at_the_edge_of_reach_is_docked_and_delivered(
    lateral_m: float, yaw_deg: float
) -> None:
    ride = CorridorRide(seed=3, model="standard-18")
    park(ride, lateral_m, yaw_deg)
    done = (MissionState.FINISHED, MissionState.FAILED)
    ride.run_until(lambda: ride.executor.state in done, max_s=300.0)
    assert ride.kinds() == ["arrived", "docked", "arrived", "undocked", "completed"]
    assert len(ride.executor.dock_results[-1].attempts) <= 3
    # towed from the crooked start onto the lane: the chair stands where it belongs
    delivered = chair_pose(Pose2D(5.0, 6.0, math.pi), "standard-18")
    chair = ride.world.truth.chair_pose(ride.placement.chair_id)
    assert chair.distance_to(delivered) < 0.05
