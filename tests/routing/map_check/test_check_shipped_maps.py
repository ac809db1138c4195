"""The check on the maps the project ships, and the report's JSON shape."""

from __future__ import annotations

import json

from check_maps import corridor

from maps import DEMO_HOSPITAL, TEST_COURSES
from protocol.hospital_map import load_map, parse_map
from routing.map_check import MapCheck, check_map, require_drivable


def test_the_demo_hospital_passes_with_no_errors_and_no_warnings() -> None:
    report = check_map(load_map(DEMO_HOSPITAL))
    assert report.problems == ()


def test_the_test_courses_only_warn_that_no_robot_lives_on_them() -> None:
    report = check_map(load_map(TEST_COURSES))
    assert not report.errors
    assert {p.rule for p in report.warnings} == {"unreachable-station"}
    assert len(report.warnings) == 12  # six courses, a start and an end each


def test_the_report_is_json_of_errors_and_warnings() -> None:
    data = corridor()
    data["lanes"][0]["path"] = [[1.0, 2.0], {"x": 12.0, "y": 2.0, "arc_radius_m": 0.3}, [12.0, 9.5]]
    data["stations"] = data["stations"][:1]  # the lobby pickup only
    report = check_map(parse_map(data, "json-test"))
    out = json.loads(json.dumps(report.to_json()))
    assert list(out) == ["errors", "warnings"]
    [error] = out["errors"]
    assert error["rule"] == "arc-radius"
    assert error["where"] == {"station": None, "lanes": ["blue-main"], "point": [12.0, 2.0]}
    assert error["message"].startswith("lane 'blue-main' path[1] at (12.00, 2.00)")
    assert out["warnings"] and all(w["rule"] == "unreachable-station" for w in out["warnings"])


def test_require_drivable_raises_with_every_error_and_passes_a_good_map() -> None:
    data = corridor()
    data["stations"][2]["pose"]["yaw_rad"] = 3.1416
    try:
        require_drivable(parse_map(data, "bad"), "maps/bad.yaml")
    except Exception as exc:  # UndrivableMap, a TowFleetError
        lines = str(exc).splitlines()
        assert lines[0] == "maps/bad.yaml: the map check found 1 error"
        assert lines[1].startswith("  error towing-yaw: destination 'lab' faces 180 deg")
    else:
        raise AssertionError("an undrivable map passed")
    assert isinstance(require_drivable(parse_map(corridor(), "good"), "good.yaml"), MapCheck)
