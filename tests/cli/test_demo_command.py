"""``towfleet demo`` without starting it: flag checks, where robots start, auto rides."""

from __future__ import annotations

import argparse
import asyncio
import json
import random
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from cli.commands.demo import banner, check_args, configure
from cli.errors import CliError
from harness.demo.auto_rides import AutoRides, AutoRideSpec, choose_ride
from harness.demo.stack import (
    DemoAccount,
    DemoPlan,
    DemoTokens,
    create_token,
    robot_ids,
    start_stations,
)
from harness.errors import HarnessError
from harness.provisioning import create_user
from maps import DEMO_HOSPITAL as DEFAULT_MAP
from protocol.hospital_map import HospitalMap, MapError, load_map, parse_map
from server.accounts import Attempt, check_sign_in
from server.db.session import Database
from tests.web.live_dispatcher import free_port
from tests.web.maps import small_map_document
from web.client import DispatcherClient
from web.models import RideRequest


def _args(tmp_path: Path, *argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    ports = ["--api-port", str(free_port()), "--dashboard-port", str(free_port())]
    return parser.parse_args(["--data-dir", str(tmp_path / "data"), *ports, *argv])


@pytest.fixture
def busy_port() -> Iterator[int]:
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        yield int(holder.getsockname()[1])


def test_flags_that_cannot_work_are_named(tmp_path: Path, busy_port: int) -> None:
    with pytest.raises(CliError, match=r"--robots must be 1\.\.20, got 0"):
        check_args(_args(tmp_path, "--robots", "0"))
    with pytest.raises(CliError, match=f"--api-port {busy_port}: the port is in use on 127.0.0.1"):
        check_args(_args(tmp_path, "--api-port", str(busy_port)))
    same = str(free_port())
    with pytest.raises(CliError, match="--api-port and --dashboard-port must differ"):
        check_args(_args(tmp_path, "--api-port", same, "--dashboard-port", same))
    with pytest.raises(MapError, match=r"no-such-map\.yaml: no such map file"):
        check_args(_args(tmp_path, "--map", str(tmp_path / "no-such-map.yaml")))
    with pytest.raises(CliError, match="--camera-hz must be positive"):
        check_args(_args(tmp_path, "--camera-hz", "0"))


def test_a_good_command_line_becomes_a_plan(tmp_path: Path) -> None:
    plan, hmap = check_args(_args(tmp_path, "--robots", "4", "--seed", "7"))
    assert (plan.robots, plan.seed, plan.map_path) == (4, 7, DEFAULT_MAP.resolve())
    assert plan.database_url == f"sqlite:///{(tmp_path / 'data' / 'towfleet.db').resolve()}"
    assert (tmp_path / "data").is_dir()
    assert hmap.name == "TowFleet demo hospital"


def test_robots_start_at_the_depot_then_the_chargers_then_on_the_lanes() -> None:
    # one floor for every robot: two never wake up at one station ("" is a spot on a lane)
    demo = load_map(DEFAULT_MAP)
    assert start_stations(demo, 5) == ["depot", "charger-1", "charger-2", "charger-3", ""]
    assert robot_ids(3) == ["tow-01", "tow-02", "tow-03"]
    small = parse_map(small_map_document())
    assert start_stations(small, 2) == ["Depot", ""]


def test_the_banner_gives_addresses_accounts_and_the_staff_token(tmp_path: Path) -> None:
    plan = DemoPlan(robots=3, data_dir=tmp_path, map_path=DEFAULT_MAP, api_port=8001)
    accounts = (DemoAccount("nurse", "staff", "pw-n"), DemoAccount("admin", "admin", "pw-a"))
    tokens = DemoTokens(staff="tft_s", admin="tft_a", accounts=accounts, viewer="tft_v")
    text = banner(plan, load_map(DEFAULT_MAP), tokens)
    assert "dashboard    http://127.0.0.1:8080" in text
    assert "API          http://127.0.0.1:8001" in text
    assert "sign in      nurse / pw-n  (staff)" in text
    assert "sign in      admin / pw-a  (admin)" in text
    assert "staff token  tft_s" in text and "tft_a" not in text  # the admin token stays private
    assert "tft_v" not in text and "pw-a" not in repr(accounts)  # the dashboard's own, no repr


@pytest.mark.slow
def test_a_token_that_cannot_be_created_says_why() -> None:
    with pytest.raises(HarnessError, match="towfleet tokens create --role staff: "):
        create_token("mysql://nowhere/db", "staff")


@pytest.mark.slow
async def test_a_demo_account_made_again_gets_the_new_password(tmp_path: Path) -> None:
    """``make demo`` twice on one data folder: the second start sets the accounts'
    new passwords instead of failing on the existing names."""
    url = f"sqlite:///{tmp_path / 'towfleet.db'}"
    await asyncio.to_thread(create_user, url, "nurse", "staff", "first-pass-phrase")
    await asyncio.to_thread(create_user, url, "nurse", "staff", "second-pass-phrase")
    db = Database(url)
    try:
        async with db.read() as session:
            old = await check_sign_in(session, "nurse", "first-pass-phrase")
            new = await check_sign_in(session, "nurse", "second-pass-phrase")
    finally:
        await db.dispose()
    assert isinstance(old, Attempt) and isinstance(new, Attempt)
    assert (old.matched, new.matched) == (False, True)
    with pytest.raises(HarnessError, match=r"towfleet users create Nurse --role staff: "):
        await asyncio.to_thread(create_user, url, "Nurse", "staff", "third-pass-phrase")


def test_auto_rides_are_seeded_and_avoid_busy_pickups(small_map: HospitalMap) -> None:
    first, again = random.Random(3), random.Random(3)
    assert [choose_ride(small_map, first, busy=set()) for _ in range(5)] == [
        choose_ride(small_map, again, busy=set()) for _ in range(5)
    ]
    ride = choose_ride(small_map, random.Random(0), busy=set())
    assert (
        ride is not None
        and ride.pickup == "Ward A bed 1"
        and ride.destination in ("Radiology", "Lab")
    )
    assert choose_ride(small_map, random.Random(0), busy={"Ward A bed 1"}) is None

    def draw(rng: random.Random) -> RideRequest:
        ride = choose_ride(small_map, rng, busy=set())
        assert ride is not None
        return ride

    models = {draw(random.Random(k)).wheelchair_model for k in range(60)}
    assert models == {"bariatric-22", "standard-18", "transport-compact"}
    rng = random.Random(1)
    urgent = sum(draw(rng).priority == "urgent" for _ in range(2000))
    assert 0.12 < urgent / 2000 < 0.18


def _dispatcher(open_rides: int, posted: list[dict[str, Any]]) -> httpx.MockTransport:
    def handler(request: httpx.Request) -> httpx.Response:
        if request.method == "GET":
            items = [
                {"id": str(i), "status": "towing", "pickup": "Ward A bed 1", "destination": "Lab",
                 "created_at": "2025-01-01T10:00:00Z"}
                for i in range(open_rides)
            ]  # fmt: skip
            items.append({"id": "99", "status": "completed", "pickup": "Ward A bed 1",
                          "destination": "Lab", "created_at": "2025-01-01T09:00:00Z"})  # fmt: skip
            return httpx.Response(200, json={"items": items, "next_cursor": None})
        body = json.loads(request.content)
        posted.append(body)
        return httpx.Response(
            201, json={"id": "7", "status": "queued", "created_at": "2025-01-01T10:00:00Z", **body}
        )

    return httpx.MockTransport(handler)


async def test_auto_rides_ask_only_while_robots_are_free(small_map: HospitalMap) -> None:
    posted: list[dict[str, Any]] = []
    reports: list[str] = []
    full = DispatcherClient("http://x", token="t", transport=_dispatcher(2, posted))
    rides = AutoRides(full, small_map, robots=2, seed=0, spec=AutoRideSpec(), report=reports.append)
    assert not await rides.tick()  # two open rides for two robots
    assert posted == []
    await full.aclose()
    free = DispatcherClient("http://x", token="t", transport=_dispatcher(0, posted))
    rides = AutoRides(free, small_map, robots=2, seed=0, report=reports.append)
    assert await rides.tick()
    (body,) = posted
    # never the extra-wide chair: its casters are wider than the Expander reaches
    assert body["pickup"] == "Ward A bed 1"
    assert body["wheelchair_model"] in ("bariatric-22", "standard-18", "transport-compact")
    urgent = " URGENT" if body["priority"] == "urgent" else ""
    model = body["wheelchair_model"]
    assert reports == [f"auto ride 7{urgent}: Ward A bed 1 → {body['destination']} ({model})"]
    await free.aclose()


def test_demo_transport_mixed_puts_every_second_robot_on_mqtt(tmp_path: Path) -> None:
    plan, _ = check_args(_args(tmp_path, "--robots", "4", "--transport", "mixed"))
    assert [plan.robot_transport(k) for k in range(4)] == ["ws", "mqtt", "ws", "mqtt"]
    assert plan.broker_url == "mqtt://127.0.0.1:1883"
    ws_only, _ = check_args(_args(tmp_path, "--robots", "2"))
    assert [ws_only.robot_transport(k) for k in range(2)] == ["ws", "ws"]


def test_demo_refuses_an_unknown_transport(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        _args(tmp_path, "--transport", "carrier-pigeon")
    assert "invalid choice: 'carrier-pigeon'" in capsys.readouterr().err
