"""``towfleet map generate|check``: files a map loads, exit codes, JSON, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from cli.main import main
from maps import DEMO_HOSPITAL
from protocol.hospital_map import load_map

WARD = Path(__file__).resolve().parents[1] / "server" / "maps" / "ward.yaml"


def test_generate_writes_a_map_that_loads_and_passes_the_same_for_the_same_seed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = tmp_path / "a.yaml", tmp_path / "b.json"
    assert main(["map", "generate", "--seed", "3", "--size", "30x20", "--out", str(a)]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"wrote {a}: 30 x 20 m, ") and "map check: 0 errors" in err
    hospital = load_map(a)
    assert hospital.floor.size_m == (30.0, 20.0) and hospital.name == "generated hospital 3"
    assert main(["map", "generate", "--seed", "3", "--size", "30x20", "--out", str(b)]) == 0
    assert json.loads(b.read_text()) == yaml.safe_load(a.read_text())
    assert main(["map", "check", str(a)]) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith(f"{a}: 0 errors, ")


def test_generate_refuses_a_bad_size_and_a_bad_suffix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "m.yaml")
    assert main(["map", "generate", "--size", "300x20", "--out", out]) == 2
    assert capsys.readouterr().err.strip() == (
        "towfleet map: error: --size: a generated floor is 26..120 m on its longer side and "
        "14..120 m on its shorter one, got 300 x 20"
    )
    assert main(["map", "generate", "--out", str(tmp_path / "m.txt")]) == 2
    assert "--out: " in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["map", "generate", "--size", "40", "--out", out])
    assert "expected WxH in metres, e.g. 40x28, got '40'" in capsys.readouterr().err


def test_check_the_demo_hospital_passes_clean(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map", "check", str(DEMO_HOSPITAL), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"errors": [], "warnings": []}


def test_check_warnings_exit_0_and_errors_exit_2_with_the_problems(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["map", "check", str(WARD)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"{WARD}: 0 errors, 1 warning"
    assert lines[1].startswith("warning unreachable-station: pickup 'Island' cannot be served")
    bad = yaml.safe_load(WARD.read_text())
    bad["lanes"][1]["path"] = [[10.0, 2.0], {"x": 10.0, "y": 5.0, "arc_radius_m": 0.3}, [13.0, 5.0]]
    bad["stations"] = [s for s in bad["stations"] if s["lane"] != "green-ward"]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    assert main(["map", "check", str(path), "--json"]) == 2
    report = json.loads(capsys.readouterr().out)
    [error] = report["errors"]
    assert error["rule"] == "arc-radius" and error["where"]["lanes"] == ["green-ward"]
    assert error["message"].startswith("lane 'green-ward' path[1] at (10.00, 5.00) is rounded")
    # the proven minimum is a parameter: lowered, the 0.3 m arc still errs (below 0.4 m)
    assert main(["map", "check", str(path), "--min-arc-radius", "0.3"]) == 2
    assert "error arc-radius: lane 'green-ward'" in capsys.readouterr().out


def test_check_a_file_that_is_not_a_map_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["map", "check", str(tmp_path / "none.yaml")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"towfleet map: error: {tmp_path / 'none.yaml'}: no such map file"
    )
