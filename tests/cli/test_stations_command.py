"""``towfleet stations``: JSON and table output, and a clean exit 2 on a bad map."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from cli.main import main
from maps import MAPS_DIR
from protocol.hospital_map import HospitalMap

DEMO = str(MAPS_DIR / "demo_hospital.yaml")


def test_json_lists_every_station(
    demo_map: HospitalMap, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["stations", "--map", DEMO, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == [s.name for s in demo_map.stations]
    first = rows[0]
    assert first == {
        "name": "lobby-1",
        "kind": "pickup",
        "lane": "red-radiology",
        "color": "red",
        "x": 6.1,
        "y": 4.5,
        "yaw_rad": pytest.approx(math.pi / 2, abs=1e-6),
        "area": "lobby",
    }
    kinds = [r["kind"] for r in rows]
    assert kinds.count("charger") == 3 and kinds.count("depot") == 1


def test_kind_filter(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stations", "--map", DEMO, "--json", "--kind", "charger"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == ["charger-1", "charger-2", "charger-3"]


def test_table_is_aligned_and_counted(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stations", "--map", DEMO]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == [
        "name",
        "kind",
        "lane",
        "color",
        "x",
        "[m]",
        "y",
        "[m]",
        "yaw",
        "[deg]",
        "area",
    ]
    assert lines[-1] == "30 stations"
    lobby = next(line for line in lines if line.startswith("lobby-1 "))
    assert lobby.split() == [
        "lobby-1",
        "pickup",
        "red-radiology",
        "red",
        "6.10",
        "4.50",
        "90.0",
        "lobby",
    ]
    assert len({line.index("pickup") for line in lines if " pickup " in line}) == 1  # one column


def test_bad_map_exits_2_with_each_problem(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    document: dict[str, Any] = yaml.safe_load(Path(DEMO).read_text(encoding="utf-8"))
    document["lanes"][0]["rgb"] = [300, 0, 0]
    document["stations"][1]["lane"] = "no-such-lane"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    assert main(["stations", "--map", str(path), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.startswith(f"towfleet stations: error: {path}: invalid map\n")
    assert "  lanes[0].rgb: each channel must be an integer from 0 to 255 (got [300, 0, 0])" in err
    assert "Traceback" not in err


def test_unknown_lane_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    document: dict[str, Any] = yaml.safe_load(Path(DEMO).read_text(encoding="utf-8"))
    document["stations"][1]["lane"] = "no-such-lane"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    assert main(["stations", "--map", str(path)]) == 2
    err = capsys.readouterr().err
    assert "  stations[1].lane: unknown lane 'no-such-lane' (known: blue-lab, " in err


def test_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stations", "--map", str(tmp_path / "none.yaml")]) == 2
    assert capsys.readouterr().err == (
        f"towfleet stations: error: {tmp_path / 'none.yaml'}: no such map file\n"
    )


def test_map_flag_is_required(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["stations", "--json"])
    assert info.value.code == 2
    assert "--map" in capsys.readouterr().err
