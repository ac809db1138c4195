"""Fleet and ride tables as HTML: every robot listed, values formatted, input escaped."""

from __future__ import annotations

import re
from datetime import UTC, datetime
from typing import Any

from web.fleet_view import FleetView
from web.tables import fleet_table_html, format_age, rides_table_html, summary_html


def _event(kind: str, data: dict[str, Any]) -> dict[str, Any]:
    return {"type": kind, "data": data}


def _rows(html: str, attr: str) -> list[str]:
    return re.findall(rf'<tr {attr}="([^"]+)"', html)


def test_format_age() -> None:
    assert [format_age(s) for s in (0, 59.9, 60, 3599, 3600, 7500)] == [
        "0 s",
        "59 s",
        "1 min",
        "59 min",
        "1 h 00 min",
        "2 h 05 min",
    ]
    assert format_age(-3) == "0 s"  # clock skew between dispatcher and dashboard


def test_fleet_table_lists_every_robot_with_its_numbers() -> None:
    view = FleetView()
    for i, name in enumerate(["Tow 3", "Tow 1", "Tow 2"]):
        robot = {
            "id": f"tow-{i}",
            "name": name,
            "status": "busy",
            "connected": True,
            "battery_soc": 0.15 + 0.3 * i,
        }
        view.apply_event(_event("robot.updated", robot), now_s=0)
    telemetry = {
        "robot_id": "tow-1",
        "speed_mps": 0.456,
        "cross_track_m": -0.0234,
        "mode": "towing",
        "battery_soc": 0.61,
    }
    view.apply_event(_event("robot.telemetry", telemetry), now_s=0)
    html = fleet_table_html(view, selected="tow-1")
    assert _rows(html, "data-robot-id") == ["tow-1", "tow-2", "tow-0"]  # sorted by name
    row = html.split('data-robot-id="tow-1"')[1].split("</tr>")[0]
    # the agent's telemetry (61 %) is newer than the robot row (45 %)
    assert "0.46 m/s" in row and "-2.3 cm" in row and "towing" in row and "61 %" in row
    assert "#eef4ff" in row  # the selected robot is highlighted
    low = html.split('data-robot-id="tow-0"')[1].split("</tr>")[0]
    assert "15 %" in low and "#c62828" in low  # low battery in red


def test_tables_escape_what_came_from_the_network() -> None:
    view = FleetView()
    view.apply_event(
        _event("robot.updated", {"id": "x", "name": "<script>alert(1)</script>"}), now_s=0
    )
    ride = {
        "id": "r1",
        "status": "failed",
        "pickup": "A",
        "destination": "B",
        "failure_reason": "<img src=x onerror=alert(1)>",
        "created_at": "2025-01-01T10:00:00Z",
    }
    view.apply_event(_event("ride.updated", ride), now_s=0)
    html = fleet_table_html(view) + rides_table_html(
        view, now=datetime(2025, 1, 1, 10, 1, tzinfo=UTC)
    )
    assert "<script>" not in html and "<img" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "&lt;img src=x onerror=alert(1)&gt;" in html


def test_ride_table_shows_active_rides_first_with_their_age() -> None:
    view = FleetView()
    view.apply_event(_event("robot.updated", {"id": "tow-01", "name": "Tow 1"}), now_s=0)
    rides = [
        ("done", "completed", "normal", "09:00"),
        ("norm", "towing", "normal", "09:50"),
        ("urg", "queued", "urgent", "09:58"),
    ]
    for rid, status, prio, created in rides:
        data = {
            "id": rid,
            "status": status,
            "priority": prio,
            "pickup": "Ward A bed 1",
            "destination": "Radiology",
            "robot_id": "tow-01",
            "created_at": f"2025-01-01T{created}:00Z",
        }
        view.apply_event(_event("ride.updated", data), now_s=0)
    html = rides_table_html(view, now=datetime(2025, 1, 1, 10, 0, 30, tzinfo=UTC))
    assert _rows(html, "data-ride-id") == ["urg", "norm", "done"]
    urgent_row = html.split('data-ride-id="urg"')[1].split("</tr>")[0]
    assert "URGENT" in urgent_row and "2 min" in urgent_row and "Tow 1" in urgent_row
    assert "10 min" in html.split('data-ride-id="norm"')[1].split("</tr>")[0]


def test_empty_tables_say_so() -> None:
    view = FleetView()
    assert "no robots registered yet" in fleet_table_html(view)
    assert "no rides yet" in rides_table_html(view, now=datetime.now(UTC))


def test_summary_shows_the_link_state() -> None:
    view = FleetView()
    view.link.state = "reconnecting"
    view.link.attempts = 3
    view.link.detail = "cannot reach the dispatcher at http://127.0.0.1:1"
    html = summary_html(view)
    assert "reconnecting (try 3)" in html and "cannot reach the dispatcher" in html
    view.link.state = "live"
    view.apply_event(_event("robot.updated", {"id": "a", "status": "idle"}), now_s=0)
    assert "live" in summary_html(view) and "1 robot (1 idle) · 0 active rides" in summary_html(
        view
    )


def test_a_blocked_robot_says_in_its_row_what_blocks_it_and_since_when() -> None:
    view = FleetView()
    since = "2026-12-22T09:30:05Z"
    blocked = {"obstacle": "object", "since": since, "reason": "blocked by an object 0.41 m "
               "ahead for 10 s <b>", "at": {"x": 5.95, "y": 6.04}}  # fmt: skip
    for rid, extra in (("tow-1", {"blocked": blocked}), ("tow-2", {})):
        robot = {"id": rid, "status": "busy", "connected": True, **extra}
        view.apply_event(_event("robot.updated", robot), now_s=0)
    html = fleet_table_html(view, now=datetime(2026, 12, 22, 9, 31, 0, tzinfo=UTC))
    row = html.split('data-robot-id="tow-1"')[1].split("</tr>")[0]
    assert "blocked by an object since 09:30:05 (55 s)" in row
    assert 'title="blocked by an object 0.41 m ahead for 10 s &lt;b&gt;"' in row  # escaped
    other = html.split('data-robot-id="tow-2"')[1].split("</tr>")[0]
    assert "blocked" not in other
    # it drove on: the dispatcher's next row has no blocked
    view.apply_event(_event("robot.updated", {"id": "tow-1", "status": "busy"}), now_s=1)
    assert "blocked" not in fleet_table_html(view)
