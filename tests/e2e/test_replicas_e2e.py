"""End to end: two ``towfleet serve`` replicas on one PostgreSQL, three agents, a kill -9.

Replica A starts first and takes the leader lock; B follows. robot-a and robot-c
link to A, robot-b to B (each agent is given both URLs, its own first), so the
ride for robot-b is decided on A and reaches the robot through B. With the first
three rides on their way, A is killed with SIGKILL: within 5 s B runs the fleet,
robot-a and robot-c link to B, every ride completes, none is assigned twice, the
audit log shows B taking over from A, and an event-stream client on B has seen
the rides A decided.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import asyncpg
import httpx
import pytest
from e2e_kit import LANES, Fleet, free_port, wait_for
from websockets.sync.client import connect

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(600)]  # replicas, agents, a fleet
POSTGRES_URL = os.environ.get(
    "TOWFLEET_TEST_POSTGRES_URL", "postgresql://postgres@127.0.0.1:5432/test"
)
TAKEOVER_S = 5.0  # [s] the bound from the kill to the other replica leading
DONE = ("completed", "failed", "cancelled")
PHASES = ["queued", "assigned", "to_pickup", "docking", "towing", "undocking", "completed"]


async def _sql(schema: str | None, query: str) -> list[asyncpg.Record]:
    settings = {"search_path": schema} if schema else None
    conn = await asyncpg.connect(POSTGRES_URL, server_settings=settings, timeout=5)
    try:
        return list(await conn.fetch(query))
    finally:
        await conn.close()


def sql(schema: str | None, query: str) -> list[asyncpg.Record]:
    return asyncio.run(_sql(schema, query))


@dataclass
class Replicas(Fleet):
    """``e2e_kit.Fleet`` on PostgreSQL (a schema of its own) with two dispatchers."""

    schema: str = field(default_factory=lambda: f"towfleet_replicas_{secrets.token_hex(4)}")
    ports: dict[str, int] = field(default_factory=lambda: {"A": free_port(), "B": free_port()})

    pickup_x_m: float = 16.0  # short lanes: the test is about the control side, not the drive
    dest_x_m: float = 9.0

    def __post_init__(self) -> None:
        super().__post_init__()
        self.db_url = POSTGRES_URL
        self.env["TOWFLEET_DATABASE_SCHEMA"] = self.schema

    def url_of(self, replica: str) -> str:
        return f"http://127.0.0.1:{self.ports[replica]}"

    def ready(self, replica: str) -> dict[str, Any]:
        return dict(httpx.get(f"{self.url_of(replica)}/readyz", timeout=5).json())

    def start_replica(self, replica: str) -> None:
        port = str(self.ports[replica])
        self._spawn(f"replica-{replica}", ["serve", "--port", port, "--database-url",
                                           self.db_url, "--map", str(self.map_path)])  # fmt: skip
        wait_for(f"replica {replica}", lambda: self.ready(replica)["status"] == "ready",
                 timeout_s=60, poll_s=0.2)  # fmt: skip

    def start_linked_agent(self, lane: str, replicas: list[str]) -> None:
        robot = f"robot-{lane}"
        urls = ",".join(self.url_of(r) for r in replicas)
        self._spawn(robot, ["agent", "--dispatcher", urls, "--token", self.tokens[robot],
                            "--robot-id", robot, "--map", str(self.map_path), "--start",
                            f"depot-{lane}", "--speed", str(self.speed), "--seed", str(ord(lane)),
                            "--state-hz", "4", "--careful-porters"])  # fmt: skip

    def use(self, replica: str) -> None:
        """Send the REST calls of ``e2e_kit.Fleet`` to this replica."""
        self.port = self.ports[replica]


class EventWatcher:
    """An event-stream client on one replica, in a thread: every ride status it is shown."""

    def __init__(self, url: str, token: str) -> None:
        ws_url = url.replace("http://", "ws://") + f"/api/v1/events?token={token}"
        self.ws = connect(ws_url, open_timeout=10)
        self.seen: dict[str, list[str]] = {}
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        try:
            for frame in self.ws:
                event = json.loads(frame)
                if event["type"] == "ride.updated":
                    statuses = self.seen.setdefault(str(event["data"]["id"]), [])
                    if not statuses or statuses[-1] != event["data"]["status"]:
                        statuses.append(event["data"]["status"])
        except Exception:  # closed at the end of the test
            return

    def close(self) -> None:
        self.ws.close()
        self.thread.join(5)


@pytest.fixture
def replicas(tmp_path: Path) -> Iterator[Replicas]:
    try:
        sql(None, "SELECT 1")
    except Exception as exc:
        if os.environ.get("TOWFLEET_REQUIRE_POSTGRES") == "1":
            pytest.fail(f"TOWFLEET_REQUIRE_POSTGRES=1 but PostgreSQL is unreachable: {exc}")
        pytest.skip(f"PostgreSQL at {POSTGRES_URL} unreachable: {exc}")
    fleet = Replicas(tmp_path, speed=4.0)
    try:
        fleet.make_tokens("staff", "admin", "viewer", robots=tuple(f"robot-{x}" for x in LANES))
        yield fleet
    finally:
        fleet.stop_all()
        sql(None, f'DROP SCHEMA IF EXISTS "{fleet.schema}" CASCADE')


def test_the_other_replica_runs_the_fleet_within_5_s_of_a_kill_9(replicas: Replicas) -> None:
    fleet = replicas
    fleet.start_replica("A")
    assert fleet.ready("A")["fleet_loops"] == "leader"
    fleet.start_replica("B")
    assert fleet.ready("B")["fleet_loops"] == "follower"
    ids = {name: fleet.ready(name)["replica"] for name in ("A", "B")}
    fleet.start_linked_agent("a", ["A", "B"])
    fleet.start_linked_agent("b", ["B", "A"])
    fleet.start_linked_agent("c", ["A", "B"])
    fleet.use("B")
    try:
        wait_for("three idle robots", lambda: [r["status"] for r in fleet.robots().values()]
                 == ["idle"] * 3, timeout_s=120)  # fmt: skip
        links = {r["robot_id"]: str(r["replica"]) for r in
                 sql(fleet.schema, "SELECT robot_id, replica FROM agent_links")}  # fmt: skip
        assert links == {"robot-a": ids["A"], "robot-b": ids["B"], "robot-c": ids["A"]}
        watcher = EventWatcher(fleet.url_of("B"), fleet.tokens["viewer"])
        lanes = ["a", "b", "c", "a"]
        rides = []
        for i, lane in enumerate(lanes):  # requested on either replica
            fleet.use("AB"[i % 2])
            rides.append(fleet.create_ride(f"pickup-{lane}", f"dest-{lane}"))
        fleet.use("B")
        in_flight = ("to_pickup", "docking", "towing")
        wait_for("three rides on their way",
                 lambda: all(fleet.ride(r)["status"] in in_flight for r in rides[:3]),
                 timeout_s=120, poll_s=0.2)  # fmt: skip
        assert fleet.ride(rides[3])["status"] == "queued"  # robot-a is busy
        killed_at = time.monotonic()
        fleet.kill("replica-A")  # SIGKILL: its connections drop, its locks are released
        wait_for("replica B to lead", lambda: fleet.ready("B")["fleet_loops"] == "leader",
                 timeout_s=TAKEOVER_S, poll_s=0.1)  # fmt: skip
        took_over_s = time.monotonic() - killed_at
        wait_for("all four rides done",
                 lambda: all(fleet.ride(r)["status"] in DONE for r in rides),
                 timeout_s=240)  # fmt: skip
    except AssertionError:
        print(fleet.logs())
        raise
    print(f"replica B led {took_over_s:.2f} s after the kill")
    final = [fleet.ride(r) for r in rides]
    assert [r["status"] for r in final] == ["completed"] * 4, [
        (r["status"], r["failure_reason"]) for r in final
    ]
    assert [r["robot_id"] for r in final] == [f"robot-{x}" for x in lanes]
    for ride in final:  # assigned once, every phase once, in order
        phases = [e["to_status"] for e in ride["events"] if e["to_status"] != "stalled"]
        assert phases == PHASES, (ride["id"], phases)
    takeovers = sql(fleet.schema, "SELECT entity_id, from_status, to_status, reason "
                    "FROM audit_log WHERE entity = 'replica' ORDER BY id")  # fmt: skip
    assert [(t["entity_id"], t["from_status"], t["to_status"]) for t in takeovers] == [
        (ids["A"], "follower", "leader"),
        (ids["B"], "follower", "leader"),
    ]
    assert "the first leader on this database" in takeovers[0]["reason"]
    assert f"taking over from replica {ids['A']}" in takeovers[1]["reason"]
    links = {r["robot_id"]: str(r["replica"]) for r in
             sql(fleet.schema, "SELECT robot_id, replica FROM agent_links")}  # fmt: skip
    assert links == {f"robot-{x}": ids["B"] for x in LANES}
    # B's event stream showed what A decided and what B did after it: the whole fleet
    wait_for("B's stream to show every ride completed",
             lambda: all(watcher.seen.get(r, [""])[-1] == "completed" for r in rides),
             timeout_s=10, poll_s=0.2)  # fmt: skip
    watcher.close()
    for ride_id in rides:  # A assigned the first three, B the fourth: B showed them all
        seen = [x for x in watcher.seen[ride_id] if x != "stalled"]
        assert "assigned" in seen, (ride_id, seen)
        assert seen == [p for p in PHASES if p in seen], (ride_id, seen)  # in order, once
