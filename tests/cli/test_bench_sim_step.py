"""``towfleet bench sim-step`` prints one JSON object with its figures."""

from __future__ import annotations

import json

import pytest

from cli.main import main
from maps import TEST_COURSES as COURSES


def test_bench_prints_the_step_costs_and_the_ride_rtf(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["bench", "sim-step", "--map", str(COURSES), "--steps", "80", "--ride-s", "0.2"]
    assert main([*args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["map"] == "test_courses.yaml" and out["robots"] == 1
    assert 0 < out["step_us_p50_standalone"] < 10_000
    assert 0 < out["step_us_p50_towing"] < 10_000
    assert out["ride_frames"] == 6  # 0.2 s at 30 Hz
    assert out["ride_rtf_camera"] > 0


def test_bench_refuses_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "sim-step", "--robots", "0"]) == 2
    assert "--robots >= 1" in capsys.readouterr().err
    assert main(["bench", "sim-step", "--map", "missing.yaml"]) == 2
    assert "missing.yaml" in capsys.readouterr().err
