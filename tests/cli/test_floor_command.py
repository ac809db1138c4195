"""``towfleet floor``: several robot agents on one simulated floor (the demo's robots)."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import subprocess
from pathlib import Path

import pytest
import yaml

from cli.commands.floor import _place, agent_tokens, configure, parse_robots
from cli.commands.sim_robots import make_floor
from cli.errors import CliError
from harness.fleet.start_spots import STATION_CLEARANCE_M, NoRoomError, start_poses
from protocol.hospital_map import load_map
from tests.e2e.e2e_kit import REPO, TOWFLEET, Fleet, e2e_map, wait_for


def _args(tmp_path: Path, *argv: str) -> argparse.Namespace:
    map_path = tmp_path / "e2e.yaml"
    if not map_path.exists():
        map_path.write_text(yaml.safe_dump(e2e_map(), sort_keys=False))
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(["--map", str(map_path), "--dispatcher", "http://127.0.0.1:9", *argv])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ((), "--robot or --mqtt-robot: name at least one robot"),
        (("--robot", "bad id"), "--robot 'bad id': 'bad id' is not a valid robot id"),
        (("--robot", "r1@nowhere"), "--robot 'r1@nowhere': unknown station 'nowhere'"),
        (("--robot", "r1", "--mqtt-robot", "r1"), "--robot: robot ids r1 are given twice"),
        (("--robot", "r1@depot-a", "--robot", "r2@depot-a"),
         "--robot: two robots cannot wake up at one station (depot-a)"),
    ],
)  # fmt: skip
def test_a_robot_list_that_cannot_work_names_the_robot(
    tmp_path: Path, argv: tuple[str, ...], message: str
) -> None:
    args = _args(tmp_path, *argv)
    with pytest.raises(CliError) as err:
        parse_robots(args, load_map(args.map))
    assert str(err.value) == message


def test_every_websocket_robot_needs_its_token(monkeypatch: pytest.MonkeyPatch) -> None:
    robots = [("r1", "", "ws"), ("r2", "", "ws"), ("v1", "", "mqtt")]
    monkeypatch.delenv("TOWFLEET_AGENT_TOKENS", raising=False)
    with pytest.raises(CliError, match=r"\$TOWFLEET_AGENT_TOKENS: no agent token for r1, r2"):
        agent_tokens(robots)
    monkeypatch.setenv("TOWFLEET_AGENT_TOKENS", "{not json")
    with pytest.raises(CliError, match=r"\$TOWFLEET_AGENT_TOKENS: not JSON"):
        agent_tokens(robots)
    monkeypatch.setenv("TOWFLEET_AGENT_TOKENS", '["r1"]')
    with pytest.raises(CliError, match="must be a JSON object of robot id to agent token"):
        agent_tokens(robots)
    monkeypatch.setenv("TOWFLEET_AGENT_TOKENS", json.dumps({"r1": "tft_1"}))
    with pytest.raises(CliError, match=r"no agent token for r2$"):
        agent_tokens(robots)
    monkeypatch.setenv("TOWFLEET_AGENT_TOKENS", json.dumps({"r1": "tft_1", "r2": "tft_2"}))
    assert agent_tokens(robots) == {"r1": "tft_1", "r2": "tft_2"}  # the MQTT robot needs none


def test_the_robots_share_one_world_and_see_each_other(tmp_path: Path) -> None:
    # robot-a at depot-a (x = 3) faces east, robot-b at charger-a 2 m ahead of it; robot-c
    # has no station and wakes up on a lane, clear of every station and robot
    args = _args(tmp_path, "--robot", "robot-a@depot-a", "--robot", "robot-b@charger-a",
                 "--robot", "robot-c")  # fmt: skip
    hospital = load_map(args.map)
    floor = make_floor(args, hospital, "floor")
    agents = _place(args, floor, parse_robots(args, hospital), {}, None)
    assert [a.robot_id for a in agents] == ["robot-a", "robot-b", "robot-c"]
    world = floor.world
    ahead = world.nearest_ahead("robot-a", reach_m=3.0)
    assert ahead is not None and (ahead.kind, ahead.owner) == ("robot", "robot-b")
    x, y, _ = world.robot("robot-c").body.pose
    for station in hospital.stations:
        assert math.hypot(station.pose.x - x, station.pose.y - y) >= STATION_CLEARANCE_M
    for other in ("robot-a", "robot-b"):
        ox, oy, _ = world.robot(other).body.pose
        assert math.hypot(ox - x, oy - y) >= 1.0


def test_a_map_without_room_says_how_many_robots_fit(tmp_path: Path) -> None:
    hospital = load_map(_args(tmp_path).map)
    with pytest.raises(NoRoomError) as err:
        start_poses(hospital, 500)
    found = re.fullmatch(
        r"the map has room for (\d+) robots along its lanes, not 500", str(err.value)
    )
    assert found is not None, str(err.value)
    room = int(found.group(1))
    assert 0 < room < 500 and len(start_poses(hospital, room)) == room


@pytest.mark.e2e
def test_a_ride_on_the_shared_floor_and_its_figures_at_the_end(tmp_path: Path) -> None:
    fleet = Fleet(tmp_path)
    robots = ("robot-a", "robot-b")
    fleet.make_tokens("staff", "admin", robots=robots)
    fleet.start_dispatcher()
    env = {**fleet.env, "TOWFLEET_AGENT_TOKENS": json.dumps({r: fleet.tokens[r] for r in robots})}
    log = (tmp_path / "floor.log").open("wb")
    proc = subprocess.Popen(
        [*TOWFLEET, "floor", "--robot", "robot-a@depot-a", "--robot", "robot-b@depot-b",
         "--dispatcher", fleet.url, "--map", str(fleet.map_path), "--speed", "4",
         "--state-hz", "4", "--careful-porters"],
        env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=log, start_new_session=True,
    )  # fmt: skip
    try:
        wait_for("both robots linked", lambda: all(fleet.robots().get(r, {}).get("connected") for r in robots),
                 timeout_s=90)  # fmt: skip
        ride = fleet.create_ride("pickup-a", "dest-a")
        wait_for("the ride completed", lambda: fleet.ride(ride)["status"] == "completed",
                 timeout_s=240)  # fmt: skip
    except AssertionError:
        print(fleet.logs(), (tmp_path / "floor.log").read_text(errors="replace")[-4000:])
        raise
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
        fleet.stop_all()
    last = (tmp_path / "floor.log").read_text().strip().splitlines()[-1]
    summary = json.loads(last)
    assert summary["robots"] == 2
    assert summary["sim_s"] > 20.0
    assert summary["real_time_factor"] > 0.0
    assert summary["collisions"] == []
