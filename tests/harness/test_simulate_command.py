"""``towfleet simulate``: one whole ride on a short corridor, its JSON, CSV and plot; bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from harness_maps import write_corridor

from cli.main import main
from harness.trace.outputs import CSV_COLUMNS

FIELDS = [
    "completed",
    "outcome",
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "distance_m",
    "cross_track_rms_m",
    "cross_track_max_m",
    "lane_losses",
    "coupling_faults",
    "docking_attempts",
    "stop_error_m",
    "max_lateral_accel_mps2",
    "max_jerk_mps3",
    "stops",
    "stops_confirmed",
]


@pytest.fixture(scope="module")
def ride(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict, Path]:
    folder = tmp_path_factory.mktemp("simulate")
    corridor = write_corridor(folder)
    argv = ["simulate", "--map", str(corridor), "--from", "ward", "--to", "xray",
            "--robot-start", "depot", "--wheelchair", "standard-18", "--seed", "3", "--json",
            "--trajectory", str(folder / "ride.csv"), "--plot", str(folder / "ride.png")]  # fmt: skip
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, json.loads(out.getvalue()), folder


@pytest.mark.e2e
def test_a_corridor_ride_completes_with_every_field(ride) -> None:  # type: ignore[no-untyped-def]
    code, summary, _ = ride
    assert code == 0, summary
    assert set(FIELDS) <= set(summary)
    assert summary["completed"] is True and summary["outcome"] == "completed"
    assert summary["docking_attempts"] >= 1 and summary["coupling_faults"] == 0
    assert summary["stop_error_m"] < 0.05
    # to the pickup (7 m), tow (5 m), back to the depot (about 2 m) plus docking moves
    assert 14.0 < summary["distance_m"] < 25.0
    rtf = summary["sim_time_s"] / summary["wall_time_s"]
    assert summary["real_time_factor"] == pytest.approx(rtf, rel=0.02)
    assert summary["cross_track_max_m"] < 0.05
    # ward, x-ray and the depot: tags 1 and 2 (0.94 m from ward and x-ray) confirm the
    # first two; tag 2 is 1.1 m from the depot too, but last seen while undocking, before
    # the way home began: the depot is reached on dead reckoning
    assert (summary["stops"], summary["stops_confirmed"]) == (3, 2)
    # CPU time of the ride: the figure other work on the machine does not inflate
    assert summary["cpu_time_s"] > 0.0
    cpu_rtf = summary["sim_time_s"] / summary["cpu_time_s"]
    assert summary["cpu_real_time_factor"] == pytest.approx(cpu_rtf, rel=0.02)


@pytest.mark.e2e
def test_the_trajectory_has_trace_columns_and_every_ride_phase(ride) -> None:  # type: ignore[no-untyped-def]
    _, summary, folder = ride
    with (folder / "ride.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    # "idle" marks the tick between the ride order and the order home
    phases = [p for p in dict.fromkeys(r["phase"] for r in rows) if p != "idle"]
    assert phases[:5] == ["to_pickup", "docking", "towing", "undocking", "returning"]
    assert float(rows[-1]["t_s"]) == pytest.approx(summary["sim_time_s"], abs=0.05)
    towing = [r for r in rows if r["phase"] == "towing"]
    assert all(r["true_chair_x_m"] for r in towing) and towing[0]["mode"] == "towing"
    assert (folder / "ride.png").stat().st_size > 10_000


def test_unknown_station_names_the_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    corridor = write_corridor(tmp_path)
    code = main(["simulate", "--map", str(corridor), "--from", "ward", "--to", "nowhere"])
    assert code == 2
    err = capsys.readouterr().err
    assert "--to: unknown station 'nowhere'" in err and "depot" in err


def test_from_without_to_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["simulate", "--map", str(write_corridor(tmp_path)), "--from", "ward"])
    assert code == 2 and "--from and --to go together" in capsys.readouterr().err


def test_a_broken_map_is_reported_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("format_version: 1\nname: x\n")
    assert main(["simulate", "--map", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "invalid map" in err and "Traceback" not in err
