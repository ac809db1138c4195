"""Loading a bad map names the file, the field path and the value, never a traceback."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from protocol.hospital_map import MapError, load_map, parse_map

WriteMap = Callable[..., Path]


def _load_error(path: Path) -> str:
    with pytest.raises(MapError) as info:
        load_map(path)
    # `raise ... from None`: the user sees the message, not a chained pydantic/YAML traceback
    err = info.value
    assert err.__cause__ is None and (err.__context__ is None or err.__suppress_context__)
    return str(info.value)


def test_tiny_map_is_valid(tiny_map: dict[str, Any], write_map: WriteMap) -> None:
    hospital = load_map(write_map(tiny_map))
    assert [lane.id for lane in hospital.lanes] == ["red-main", "yellow-main"]
    assert hospital.station("a").pose.pose().x_m == 2.0


def _set(doc: dict[str, Any], path: str, value: Any) -> None:
    """Set ``doc`` at a dotted path with list indices, e.g. ``lanes.0.rgb``."""
    *parents, last = path.split(".")
    node: Any = doc
    for part in parents:
        node = node[int(part)] if part.isdigit() else node[part]
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("lanes.0.rgb", [300, 0, 0], ["lanes[0].rgb:", "0 to 255", "[300, 0, 0]"]),
        ("lanes.0.rgb", [1, 2], ["lanes[0].rgb: too few items (got [1, 2])"]),
        (
            "lanes.0.path.1",
            [1.0, 0.0, 3.0],
            ["lanes[0].path[1]: a vertex is [x, y]", "[1.0, 0.0, 3.0]"],
        ),
        ("lanes.0.id", "Red Main", ["lanes[0].id:", '"Red Main"']),
        ("lanes.1.path.1", [12.0, 2.9], ["lanes[1].path[1]:", "(12.0, 2.9)", "outside the floor"]),
        (
            "lanes.0.path.1.arc_radius_m",
            5.0,
            ["lanes[0].path[0]..path[1]:", "arc_radius_m=5.0", "4.000 m long"],
        ),
        ("lanes.0.path.1.arc_radius_m", -1.0, ["lanes[0].path[1].arc_radius_m:", "-1.0"]),
        (
            "lanes.0.path.0",
            {"x": 1.0, "y": 3.0, "arc_radius_m": 1.0},
            ["lanes[0].path[0].arc_radius_m:", "end vertex cannot be rounded"],
        ),
        (
            "stations.0.lane",
            "blue-x",
            ["stations[0].lane:", "'blue-x'", "known: red-main, yellow-main"],
        ),
        ("stations.0.kind", "office", ["stations[0].kind:", '"office"', "'pickup'"]),
        ("stations.0.pose.y", 3.5, ["stations[0].pose:", "0.500 m from lane 'red-main'"]),
        ("stations.0.pose.yaw_rad", 1.0, ["stations[0].pose.yaw_rad:", "1.0 is 57.3 deg off"]),
        ("stations.0.area", "ward-z", ["stations[0].area:", "unknown area 'ward-z'"]),
        ("stations.0.colour", "red", ["stations[0].colour: unknown field", "allowed: name, kind"]),
        ("fiducials.0.y", 3.02, ["fiducials[0]:", "overlaps", "lane 'red-main'"]),
        ("fiducials.0.id", 50, ["fiducials[0].id:", "50 is not in DICT_4X4_50"]),
        ("floor.size_m", "big", ["floor.size_m:", '"big"']),
        ("floor.size_m", [0.0, 6.0], ["floor.size_m:", "(0, 500]"]),
        ("floor.checker_rgb", [60, 60, 260], ["floor.checker_rgb:", "0 to 255"]),
        (
            "floor.flecks",
            {"density_per_m2": 500.0, "rgb": [[20, 20, 20], [0, 300, 0]]},
            ["floor.flecks.rgb:", "0 to 255"],
        ),
        ("floor.flecks", {"density_per_m2": 500.0}, ["floor.flecks.rgb: required field"]),
        (
            "floor.flecks",
            {"density_per_m2": 500.0, "rgb": [[9, 9, 9]], "colour": 1},
            ["floor.flecks.colour: unknown field", "allowed: density_per_m2, size_m, rgb"],
        ),
        ("format_version", 2, ["format_version:", "2"]),
    ],
)
def test_error_names_file_field_and_value(
    tiny_map: dict[str, Any], write_map: WriteMap, field: str, value: Any, expected: list[str]
) -> None:
    _set(tiny_map, field, value)
    path = write_map(tiny_map)
    message = _load_error(path)
    first, *problems = message.splitlines()
    assert first == f"{path}: invalid map"
    assert len(problems) == 1, message
    for text in expected:
        assert text in problems[0], message


def test_missing_field(tiny_map: dict[str, Any], write_map: WriteMap) -> None:
    del tiny_map["lanes"][0]["rgb"]
    assert "  lanes[0].rgb: required field is missing" in _load_error(write_map(tiny_map))


def test_duplicate_station_name(tiny_map: dict[str, Any], write_map: WriteMap) -> None:
    tiny_map["stations"].append(dict(tiny_map["stations"][0]))
    assert "  stations[1].name: duplicate value 'a'" in _load_error(write_map(tiny_map))


def test_course_station_on_another_lane(tiny_map: dict[str, Any], write_map: WriteMap) -> None:
    tiny_map["courses"] = [{"name": "c", "lane": "yellow-main", "start": "a", "end": "nowhere"}]
    message = _load_error(write_map(tiny_map))
    assert (
        "courses[0].start: station 'a' sits on lane 'red-main', not on the course lane" in message
    )
    assert "courses[0].end: unknown station 'nowhere'" in message


def test_every_problem_is_reported_one_per_line(
    tiny_map: dict[str, Any], write_map: WriteMap
) -> None:
    tiny_map["lanes"][0]["rgb"] = [0, 0, 999]
    tiny_map["stations"][0]["lane"] = "nope"
    tiny_map["fiducials"][0]["x"] = -1.0
    lines = _load_error(write_map(tiny_map)).splitlines()
    assert len(lines) == 2  # the rgb error stops validation before the cross-references
    tiny_map["lanes"][0]["rgb"] = [0, 0, 99]
    lines = _load_error(write_map(tiny_map)).splitlines()
    assert lines[1].startswith("  fiducials[0]: point (-1.0, 3.3) lies outside the floor")
    assert lines[2].startswith("  stations[0].lane: unknown lane 'nope'")
    assert len(lines) == 3


def test_station_may_face_against_the_lane(tiny_map: dict[str, Any]) -> None:
    tiny_map["stations"][0]["pose"]["yaw_rad"] = math.pi - 0.05
    assert parse_map(tiny_map).station("a").pose.yaw_rad == pytest.approx(math.pi - 0.05)


def test_yaml_syntax_error_gives_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("format_version: 1\nlanes: [\n  - id: a\n", encoding="utf-8")
    message = _load_error(path)
    assert message.startswith(f"{path}: not valid YAML at line ")
    assert "\n" not in message


def test_json_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"format_version": 1,\n "name": }', encoding="utf-8")
    assert _load_error(path).startswith(f"{path}: not valid JSON at line 2, column 10: ")


def test_json_map_loads(tiny_map: dict[str, Any], tmp_path: Path) -> None:
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(tiny_map), encoding="utf-8")
    assert load_map(path).name == "tiny"


def test_missing_file(tmp_path: Path) -> None:
    assert _load_error(tmp_path / "absent.yaml") == f"{tmp_path / 'absent.yaml'}: no such map file"


def test_top_level_must_be_a_mapping(tmp_path: Path) -> None:
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n", encoding="utf-8")
    assert _load_error(path) == f"{path}: the top level must be a mapping, got list"


def test_parse_map_names_its_source(tiny_map: dict[str, Any]) -> None:
    tiny_map["lanes"][1]["width_m"] = 2.0
    with pytest.raises(MapError, match=r"^dispatcher upload: invalid map\n  lanes\[1\]\.width_m"):
        parse_map(tiny_map, "dispatcher upload")


def test_maps_compare_by_value_after_their_centrelines_are_cached(
    tiny_map: dict[str, Any],
) -> None:
    a, b = parse_map(tiny_map, source="a.yaml"), parse_map(tiny_map, source="b.yaml")
    assert a.lanes[0].length_m == pytest.approx(b.lanes[0].length_m)  # caches the arrays
    assert a == b
    assert a.lanes[0] == b.lanes[0]
    assert a != a.model_copy(update={"name": "other"})
    assert len({a.stations[0], b.stations[0]}) == 1
