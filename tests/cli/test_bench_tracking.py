"""``towfleet bench tracking``: paper-exact rows beside the default and the baselines."""

from __future__ import annotations

import json
from typing import Any

import pytest

from cli.bench.tracking_summary import summarize
from cli.main import main


def _run(profile: str, controller: str, rms_m: float, *, completed: bool = True) -> dict[str, Any]:
    return {
        "course": "left-90",
        "profile": profile,
        "controller": controller,
        "lighting": "nominal",
        "wheelchair": "standard-18",
        "completed": completed,
        "cross_track_rms_m": rms_m,
        "outcome": "completed" if completed else "lane_lost",
        "failed_at_m": None if completed else 2.88,
        "failure_reason": None if completed else "lane lost: no tape in view",
    }


def test_the_best_baseline_is_the_lowest_that_completes_every_run() -> None:
    runs = [
        _run("default", "paper", 0.006),
        _run("default", "paper", 0.008),
        _run("paper-exact", "paper", 0.17),
        _run("paper-exact", "paper", 0.19),
        _run("baseline", "stanley", 0.010),
        _run("baseline", "stanley", 0.012),
        _run("baseline", "visual-servo", 0.001),  # better, but failed one run
        _run("baseline", "visual-servo", 0.02, completed=False),
    ]
    (entry,) = summarize(runs, ["left-90"])
    assert entry["best_baseline"] == "stanley"
    assert entry["best_baseline_rms_m"] == pytest.approx(0.011)
    assert entry["ratio_to_best_baseline"] == pytest.approx(0.007 / 0.011, abs=1e-3)
    assert entry["meets_ratio_target"] is True
    assert entry["profiles"]["paper-exact paper"]["rms_m"] == pytest.approx(0.18)
    servo = entry["profiles"]["baseline visual-servo"]
    assert servo["completed"] == 1 and servo["runs"] == 2
    assert servo["failures"] == [
        {
            "lighting": "nominal",
            "wheelchair": "standard-18",
            "outcome": "lane_lost",
            "failed_at_m": 2.88,
            "reason": "lane lost: no tape in view",
        }
    ]


def test_the_defaults_own_law_alone_is_no_baseline_for_it() -> None:
    runs = [
        _run("default", "preview", 0.008),
        _run("baseline", "preview", 0.007),
        _run("baseline", "paper", 0.010),
    ]
    (entry,) = summarize(runs, ["left-90"])
    assert entry["best_baseline"] == "paper"
    assert entry["ratio_to_best_baseline"] == pytest.approx(0.8)


def test_bench_tracking_refuses_an_unknown_setting(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "tracking", "--set", "warp_drive=on"]) == 2
    assert "--set: unknown agent setting 'warp_drive'" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_reports_paper_rows_and_a_visual_servo_that_stops_at_the_end(
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["bench", "tracking", "--courses", "straight", "--lighting", "nominal"]
    args += ["--wheelchairs", "standard-18", "--controllers", "visual-servo", "--jobs", "2"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {(r["profile"], r["controller"]): r for r in out["runs"]}
    assert set(rows) == {
        ("default", "preview"),
        ("paper-exact", "paper"),
        ("baseline", "visual-servo"),
    }
    assert all(r["completed"] for r in rows.values()), out["runs"]
    assert rows["paper-exact", "paper"]["lane_prior"] is False
    servo = rows["baseline", "visual-servo"]
    assert servo["outcome"] == "completed" and servo["stop_error_m"] < 0.05
    (entry,) = out["summary"]
    assert entry["course"] == "straight" and entry["best_baseline"] == "visual-servo"
    assert set(entry["profiles"]) == {
        "default preview",
        "paper-exact paper",
        "baseline visual-servo",
    }
