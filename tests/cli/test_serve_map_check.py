"""``towfleet serve`` checks its map: errors refuse to start (exit 2 with the problems),
warnings are told and the dispatcher starts."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from cli.commands.serve import prepare, settings_from
from cli.main import main

WARD = Path(__file__).resolve().parents[1] / "server" / "maps" / "ward.yaml"


@pytest.mark.slow  # migrates a fresh SQLite database first
def test_serve_refuses_a_map_with_a_check_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = yaml.safe_load(WARD.read_text())
    cardiology = next(s for s in data["stations"] if s["name"] == "Cardiology")
    cardiology["pose"]["yaw_rad"] = math.pi  # rides tow east into it: it must face east
    path = tmp_path / "backwards.yaml"
    path.write_text(yaml.safe_dump(data))
    db = ["--database-url", f"sqlite:///{tmp_path / 't.db'}"]
    assert main(["serve", "--map", str(path), *db]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == f"towfleet serve: error: {path}: the map check found 1 error"
    assert lines[1] == (
        "  error towing-yaw: destination 'Cardiology' faces 180 deg, but no towing route from "
        "'Lobby' arrives heading that way: a towing robot cannot turn round on a tape to "
        "dock; face it the way rides arrive, or mark a turn-around on the way"
    )


@pytest.mark.slow  # migrates a fresh SQLite database first
def test_serve_prepares_a_map_with_warnings_and_hands_them_on(tmp_path: Path) -> None:
    settings = settings_from({"map_path": WARD, "database_url": f"sqlite:///{tmp_path / 't.db'}"})
    hospital, check = prepare(settings)
    assert hospital.name == "test-ward" and not check.errors
    assert [p.where.station for p in check.warnings] == ["Island"]
