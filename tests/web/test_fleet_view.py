"""FleetView: event envelopes in seq order, stale and malformed events, trails and
the chairs the scene draws."""

from __future__ import annotations

from typing import Any

import pytest

from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG
from web.fleet_view import FleetView, TimeSeries, Trail, TrailSpec


def robot(
    robot_id: str = "tow-01", *, x: float = 1.0, status: str = "idle", **extra: Any
) -> dict[str, Any]:
    return {
        "id": robot_id,
        "name": robot_id,
        "status": status,
        "pose": {"x": x, "y": 2.0, "yaw_rad": 0.0},
        **extra,
    }


def ride(
    ride_id: str, status: str, *, updated: str = "2025-01-01T10:00:00Z", **extra: Any
) -> dict[str, Any]:
    return {
        "id": ride_id,
        "status": status,
        "pickup": "Ward A bed 1",
        "destination": "Radiology",
        "created_at": "2025-01-01T09:59:00Z",
        "updated_at": updated,
        **extra,
    }


def event(kind: str, seq: int | None, data: dict[str, Any]) -> dict[str, Any]:
    return {"type": kind, "seq": seq, "at": "2025-01-01T10:00:00Z", "data": data}


def test_events_apply_in_seq_order_and_stale_ones_are_dropped() -> None:
    view = FleetView()
    assert view.apply_event(event("robot.updated", 1, robot(status="idle")), now_s=0.0) == "applied"
    assert view.apply_event(event("robot.updated", 2, robot(status="busy")), now_s=0.1) == "applied"
    # a late copy of seq 1 must not roll the robot back to idle
    assert view.apply_event(event("robot.updated", 1, robot(status="idle")), now_s=0.2) == "stale"
    assert view.apply_event(event("robot.updated", 2, robot(status="idle")), now_s=0.2) == "stale"
    assert view.robots["tow-01"].status == "busy"
    assert view.last_seq == 2
    assert not view.gap_detected


def test_a_seq_gap_asks_for_a_resync_and_a_new_stream_starts_over() -> None:
    view = FleetView()
    view.apply_event(event("robot.updated", 5, robot()), now_s=0.0)
    view.apply_event(event("robot.updated", 9, robot(status="busy")), now_s=0.0)
    assert view.gap_detected
    assert view.robots["tow-01"].status == "busy"  # the event after a gap still applies
    view.start_stream()
    assert (
        view.apply_event(event("robot.updated", 1, robot(status="paused")), now_s=0.0) == "applied"
    )
    assert view.robots["tow-01"].status == "paused"


def test_an_older_copy_of_a_ride_does_not_overwrite_a_newer_one() -> None:
    view = FleetView()
    view.apply_event(
        event("ride.updated", 1, ride("r1", "towing", updated="2025-01-01T10:05:00Z")), now_s=0
    )
    # a REST snapshot fetched before that event still says "assigned"
    view.load_rides(
        [view.rides["r1"].model_copy(update={"status": "assigned", "updated_at": None})]
    )
    assert view.rides["r1"].status == "towing"
    outcome = view.apply_event(
        event("ride.updated", 2, ride("r1", "to_pickup", updated="2025-01-01T10:01:00Z")), now_s=0
    )
    assert outcome == "stale"
    assert view.rides["r1"].status == "towing"


def test_malformed_events_are_counted_not_raised() -> None:
    view = FleetView()
    assert view.apply_event({"seq": 1}, now_s=0.0) == "invalid"
    assert view.apply_event(event("ride.updated", 2, {"id": "r1"}), now_s=0.0) == "invalid"
    assert "ride.updated seq 2: status: Field required" in view.rejected
    assert view.apply_event(event("fleet.exploded", 3, {}), now_s=0.0) == "unknown_type"
    assert view.rides == {}


def test_telemetry_with_one_bad_field_still_moves_the_robot() -> None:
    view = FleetView()
    view.load_robots([], now_s=0.0)
    data = {
        "robot_id": "tow-01",
        "pose": {"x": 4.0, "y": 2.5, "yaw_rad": 1.0},
        "arc": "not a polyline",
        "waypoints": [[4.2, 2.5], [4.4, 2.5]],
        "cross_track_m": -0.03,
    }
    assert view.apply_event(event("robot.telemetry", 1, data), now_s=1.0) == "applied"
    tel = view.telemetry["tow-01"]
    assert tel.arc is None
    assert tel.waypoints == [(4.2, 2.5), (4.4, 2.5)]
    assert view.poses["tow-01"].x_m == 4.0
    _, d = view.cross_track["tow-01"].arrays(1.0)
    assert list(d) == [-0.03]


def test_route_legs_accept_the_dispatcher_leg_shape() -> None:
    view = FleetView()
    leg = {
        "lane_id": "blue-main",
        "color": "blue",
        "rgb": [30, 90, 220],
        "start_xy": [4, 2],
        "end_xy": [10, 6],
    }
    view.apply_event(event("robot.telemetry", 1, {"robot_id": "a", "route_legs": [leg]}), now_s=0)
    (parsed,) = view.telemetry["a"].route
    assert parsed.lane == "blue-main" and parsed.start == (4.0, 2.0) and parsed.rgb == (30, 90, 220)


def test_snapshot_drops_robots_that_are_gone() -> None:
    view = FleetView()
    view.apply_event(event("robot.updated", 1, robot("a")), now_s=0)
    view.apply_event(event("robot.telemetry", 2, {"robot_id": "a", "cross_track_m": 0.01}), now_s=0)
    from web.models import RobotInfo

    view.load_robots([RobotInfo.model_validate(robot("b"))], now_s=1)
    assert set(view.robots) == {"b"}
    assert "a" not in view.trails and "a" not in view.cross_track and "a" not in view.telemetry


def test_trail_is_bounded_in_points_and_age_and_fades() -> None:
    trail = Trail(TrailSpec(max_points=5, max_age_s=10.0, min_step_m=0.05))
    assert trail.add(0.0, 0.0, 0.0)
    assert not trail.add(0.5, 0.01, 0.0)  # moved 1 cm: no new point
    for i in range(1, 9):
        trail.add(float(i), 0.1 * i, 0.0)
    assert len(trail) == 5
    assert trail.xy()[:, 0] == pytest.approx([0.4, 0.5, 0.6, 0.7, 0.8])
    fade = trail.fade(8.0)
    assert fade[-1] == pytest.approx(1.0)
    assert fade[0] == pytest.approx(1.0 - 4.0 / 10.0)
    assert list(fade) == sorted(fade)  # older is fainter
    trail.prune(15.5)  # points stamped 4..5 are older than 10 s now
    assert trail.xy()[:, 0] == pytest.approx([0.6, 0.7, 0.8])


def test_trail_restarts_after_a_jump() -> None:
    trail = Trail()
    trail.add(0.0, 0.0, 0.0)
    trail.add(1.0, 0.5, 0.0)
    trail.add(2.0, 9.0, 0.0)  # relocalised 8.5 m away
    assert trail.xy().tolist() == [[9.0, 0.0]]


def test_time_series_keeps_only_its_window() -> None:
    series = TimeSeries(window_s=5.0)
    for second in range(10):
        series.add(float(second), 0.01 * second)
    series.add(9.5, float("nan"))
    t, v = series.arrays(9.0)
    assert t.tolist() == [-5.0, -4.0, -3.0, -2.0, -1.0, 0.0]
    assert v[-1] == pytest.approx(0.09)


def test_waiting_chair_sits_behind_the_pickup_docking_pose(small_map: HospitalMap) -> None:
    view = FleetView()
    view.set_map(small_map)
    view.load_rides([])
    view.apply_event(
        event("ride.updated", 1, ride("r1", "queued", wheelchair_model="bariatric-22")), now_s=0
    )
    chairs = view.waiting_chairs()
    pose, model = chairs["r1"]
    l_v = WHEELCHAIR_CATALOG["bariatric-22"].l_v_m
    # the pickup "Ward A bed 1" docks at (4, 2) heading +x: the chair frame is l_v behind
    assert (pose.x_m, pose.y_m, pose.yaw_rad) == pytest.approx((4.0 - l_v, 2.0, 0.0))
    assert model == "bariatric-22"


def test_chair_moves_from_the_station_onto_the_robot(small_map: HospitalMap) -> None:
    view = FleetView()
    view.set_map(small_map)
    view.apply_event(event("robot.updated", 1, robot("a", ride_id="r1")), now_s=0)
    view.apply_event(event("ride.updated", 2, ride("r1", "docking", robot_id="a")), now_s=0)
    assert set(view.waiting_chairs()) == {"r1"} and view.docked_chair("a") is None
    docked = {"robot_id": "a", "wheelchair": {"docked": True, "model": "transport-compact"}}
    view.apply_event(event("robot.telemetry", 3, docked), now_s=0)
    assert view.waiting_chairs() == {}
    assert view.docked_chair("a") == "transport-compact"


def test_towing_ride_implies_a_docked_chair_without_telemetry(small_map: HospitalMap) -> None:
    view = FleetView()
    view.set_map(small_map)
    view.apply_event(event("robot.updated", 1, robot("a", ride_id="r1")), now_s=0)
    view.apply_event(event("ride.updated", 2, ride("r1", "towing", robot_id="a")), now_s=0)
    assert view.docked_chair("a") == "standard-18"
    view.apply_event(
        event(
            "ride.updated", 3, ride("r1", "completed", robot_id="a", updated="2025-01-01T10:09:00Z")
        ),
        now_s=0,
    )
    assert view.docked_chair("a") is None


def test_set_map_reports_change_only_for_a_different_map(small_map: HospitalMap) -> None:
    view = FleetView()
    assert view.set_map(small_map)
    assert not view.set_map(small_map.model_copy())
    assert view.map_revision == 1
    assert view.set_map(small_map.model_copy(update={"name": "other"}))
    assert view.map_revision == 2


def test_active_rides_put_urgent_first_then_oldest() -> None:
    view = FleetView()
    view.load_rides([])
    for rid, created, priority in (
        ("old", "09:00", "normal"),
        ("new", "09:30", "normal"),
        ("urg", "09:45", "urgent"),
    ):
        data = ride(rid, "queued", priority=priority, created_at=f"2025-01-01T{created}:00Z")
        view.apply_event(event("ride.updated", None, data), now_s=0)
    view.apply_event(event("ride.updated", None, ride("done", "completed")), now_s=0)
    assert [r.id for r in view.active_rides()] == ["urg", "old", "new"]
    assert [r.id for r in view.recent_finished_rides(5)] == ["done"]


def test_a_snapshot_row_does_not_pull_a_streaming_robot_back() -> None:
    from web.models import RobotInfo

    view = FleetView()
    view.apply_event(
        event("robot.telemetry", 1, {"robot_id": "a", "pose": {"x": 5.0, "y": 2.0, "yaw_rad": 0}}),
        now_s=10.0,
    )
    row = RobotInfo.model_validate(
        robot("a", x=4.0, status="busy")
    )  # written before that telemetry
    view.load_robots([row], now_s=10.5)
    assert view.robots["a"].status == "busy"
    assert view.poses["a"].x_m == 5.0
    view.load_robots([row], now_s=13.0)  # the agent went quiet: the row's pose is all we have
    assert view.poses["a"].x_m == 4.0


def test_trail_point_numbers_survive_ageing() -> None:
    trail = Trail(TrailSpec(max_points=5, max_age_s=100.0, min_step_m=0.01))
    for i in range(8):
        trail.add(float(i), 0.1 * i, 0.0)
    assert trail.added == 8 and trail.first_index == 3  # points 3..7 are kept
    assert trail.xy()[0, 0] == pytest.approx(0.3)
