"""``towfleet bench docking`` prints one JSON object with its figures."""

from __future__ import annotations

import json

import pytest

from cli.main import main


@pytest.mark.slow
def test_bench_prints_success_attempts_and_estimate_errors(
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["bench", "docking", "--count", "4", "--far", "1", "--workers", "1", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["trials"] == 4 and out["docked"] == 4
    assert out["success_within_3_attempts"] == 1.0
    assert sum(out["attempts"].values()) == 4
    error = out["estimate_error"]
    assert error["sightings"] >= 4 and error["lateral_m"]["p95"] < 0.01
    assert error["yaw_deg"]["p95"] < 1.0
    assert out["out_of_reach"] == {
        **out["out_of_reach"],
        "trials": 1,
        "reported_to_staff": 1,
        "docked": 0,
    }
    assert out["failures"] == []


def test_bench_refuses_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "docking", "--count", "0"]) == 2
    assert "--count and --workers must be at least 1" in capsys.readouterr().err
