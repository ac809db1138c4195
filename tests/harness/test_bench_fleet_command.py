"""``towfleet bench fleet`` end to end at a tiny size: a real dispatcher, two live agents."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import pytest

from cli.main import main

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]  # a fleet run
SIM_S = 5  # [s] simulated


@pytest.fixture(scope="module")
def traced_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    """One fleet run, with people, an obstacle and a trace, for the figures and the trace
    tests both: a fleet's start (dispatcher, shard processes) is most of each run's time."""
    trace = tmp_path_factory.mktemp("fleet") / "trace"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["bench", "fleet", "--robots", "2", "--sim-seconds", str(SIM_S),
                     "--people", "3", "--obstacles", "1", "--json", "--trace", str(trace)])  # fmt: skip
    assert code == 0
    return json.loads(out.getvalue()), trace


def test_two_agents_on_one_floor_report_the_fleet_figures(
    traced_run: tuple[dict[str, Any], Path],
) -> None:
    result, _ = traced_run
    assert result["robots"] == 2 and result["camera_hz"] == 15.0
    assert result["sim_seconds"] == pytest.approx(SIM_S, abs=0.05)
    assert result["real_time_factor"] > 0.0
    assert result["connected_at_end"] == 2  # both agents held their links to the dispatcher
    assert result["rides_requested"] == 2  # one ride per robot while the pickups allow
    assert sum(result["ride_statuses"].values()) == 2
    assert result["processes"] == 2  # one robot in each shard: no more shards than robots
    assert result["agent_threads"] == 1
    assert sum(result["robots_by_phase_mean"].values()) == pytest.approx(2.0)
    assert 0.0 <= result["robots_driving_mean"] <= 2.0
    assert result["agents_cpu_s"] >= 0.0 and result["cpu_real_time_factor"] > 0.0
    # one floor: the shards exchanged poses, people walked, nothing was hit
    assert (result["people"], result["obstacles"]) == (3, 1)
    assert result["collisions"] == 0 and result["collisions_by_kind"] == {}
    assert result["failures"] == []
    assert result["near_misses"] >= 0 and result["time_blocked_s"] >= 0.0
    assert result["rides_per_hour"] >= 0.0 and result["sync_period_s"] == 0.1


def test_a_traced_fleet_run_writes_every_robot_each_second_and_the_traffic_table(
    traced_run: tuple[dict[str, Any], Path],
) -> None:
    _, trace = traced_run
    rows = [json.loads(line) for f in sorted(trace.glob("shard-*.jsonl")) for line in f.open()]
    assert {r["robot"] for r in rows} == {"fleet-01", "fleet-02"}
    assert len(rows) == 2 * SIM_S  # each robot once a simulated second, t = 0 .. 4
    assert all(len(r["pose"]) == 3 and r["phase"] and r["connected"] for r in rows)
    staff = [json.loads(line) for line in (trace / "dispatcher.jsonl").open()]
    assert staff and all(d["traffic"]["enabled"] for d in staff)
    assert {r["id"] for r in staff[-1]["robots"]} == {"fleet-01", "fleet-02"}
    assert (trace / "dispatcher.log").exists()  # the assigner's and traffic's log, kept


def test_bad_people_and_obstacle_counts_are_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "fleet", "--robots", "2", "--people", "-1"]) == 2
    assert "--people: -1 must be in 0..500" in capsys.readouterr().err
    assert main(["bench", "fleet", "--robots", "2", "--obstacles", "101"]) == 2
    assert "--obstacles: 101 must be in 0..100" in capsys.readouterr().err


def test_a_bad_thread_count_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "fleet", "--robots", "2", "--threads", "0"]) == 2
    assert "--threads: 0 must be in 1..16" in capsys.readouterr().err


def test_a_bad_process_count_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "fleet", "--robots", "2", "--processes", "17"]) == 2
    assert "--processes: 17 must be in 1..16" in capsys.readouterr().err


def test_too_many_robots_for_the_map_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "fleet", "--robots", "500", "--sim-seconds", "1"]) == 2
    assert "--robots 500: the map has room for" in capsys.readouterr().err
