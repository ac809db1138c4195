"""End to end: one robot on the WebSocket agent link, one on VDA 5050 over MQTT.

A dispatcher subprocess serves both transports at once (the machine's Mosquitto,
topics under a fresh interface name); two ``towfleet agent`` subprocesses, one per
transport, run their full stack against their own simulated robot. Rides on both
lanes run side by side through the same services and both complete, the MQTT
robot pausing and resuming on the way. Every message either side published on
the broker validates against the VDA 5050 2.1 schemas; after its agent stops, the
MQTT robot's retained connection topic says OFFLINE.
"""

from __future__ import annotations

import secrets
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from broker_sniffer import Sniffer, clear_retained
from vda_npm import schema_errors

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
from e2e_kit import Fleet, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]
TOPICS = ("order", "instantActions", "state", "visualization", "connection", "factsheet")


@pytest.fixture(scope="module")
def mixed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Fleet, Sniffer]]:
    # short lanes: the test is about two transports side by side, not the drive
    fleet = Fleet(Path(tmp_path_factory.mktemp("mixed")), speed=4.0, pickup_x_m=16.0, dest_x_m=9.0)
    interface = f"tf-{secrets.token_hex(4)}"
    fleet.use_broker(interface)
    sniffer = Sniffer(f"{interface}/#")
    try:
        fleet.make_tokens("staff", "admin", robots=("robot-a",))
        fleet.start_dispatcher()
        fleet.start_agent("a", transport="ws")
        fleet.start_agent("b", transport="mqtt")
        wait_for(
            "two idle robots",
            lambda: (
                sorted((k, r["status"], r["connected"]) for k, r in fleet.robots().items())
                == [("robot-a", "idle", True), ("robot-b", "idle", True)]
            ),
            timeout_s=90,
        )
        yield fleet, sniffer
    finally:
        fleet.stop_all()
        sniffer.close()
        clear_retained(
            [f"{interface}/v2/TowFleet/robot-b/{t}" for t in ("connection", "factsheet")]
        )


def _command(fleet: Fleet, robot: str, verb: str) -> None:
    r = httpx.post(f"{fleet.url}/api/v1/robots/{robot}/{verb}",
                   headers={"Authorization": f"Bearer {fleet.tokens['admin']}"}, timeout=10)  # fmt: skip
    assert r.status_code == 200, r.text


def test_a_websocket_and_an_mqtt_robot_complete_rides_side_by_side(
    mixed: tuple[Fleet, Sniffer], vda_validators: dict[str, Any]
) -> None:
    fleet, sniffer = mixed
    rides = {lane: fleet.create_ride(f"pickup-{lane}", f"dest-{lane}") for lane in ("a", "b")}
    seen: dict[str, set[str]] = {lane: set() for lane in rides}

    def both_done() -> bool:
        for lane, ride_id in rides.items():
            seen[lane].add(fleet.ride(ride_id)["status"])
        return all("completed" in s or "failed" in s for s in seen.values())

    try:
        wait_for("robot-b driving", lambda: fleet.robots()["robot-b"]["status"] == "busy",
                 timeout_s=60)  # fmt: skip
        _command(fleet, "robot-b", "pause")
        sniffer.wait_for("robot-b paused in its VDA state",
                         lambda: any(s.get("paused") for s in sniffer.of("state")), timeout_s=20)  # fmt: skip
        _command(fleet, "robot-b", "resume")
        wait_for("both rides done", both_done, timeout_s=200, poll_s=0.3)
    except AssertionError:
        print(fleet.logs())
        raise
    for lane, ride_id in rides.items():
        ride = fleet.ride(ride_id)
        assert ride["status"] == "completed", (lane, ride, fleet.logs())
        assert ride["robot_id"] == f"robot-{lane}"
        assert {"to_pickup", "towing"} <= seen[lane], seen[lane]
    kinds = [a["actionType"] for m in sniffer.of("instantActions") for a in m["actions"]]
    assert {"stateRequest", "startPause", "stopPause"} <= set(kinds), kinds
    orders = sniffer.of("order")
    assert orders and orders[0]["nodes"][1]["actions"][0]["actionType"] == "dock"
    _all_valid(sniffer, vda_validators)


def test_the_mqtt_robot_says_offline_when_its_agent_stops(mixed: tuple[Fleet, Sniffer]) -> None:
    fleet, sniffer = mixed
    proc = fleet.procs["robot-b"]
    proc.send_signal(2)  # SIGINT: the agent's graceful stop
    proc.wait(timeout=30)
    sniffer.wait_for("OFFLINE", lambda: sniffer.of("connection")[-1]["connectionState"] == "OFFLINE",
                     timeout_s=10)  # fmt: skip
    wait_for(
        "robot-b disconnected", lambda: not fleet.robots()["robot-b"]["connected"], timeout_s=10
    )
    assert fleet.robots()["robot-a"]["connected"]


def _all_valid(sniffer: Sniffer, validators: dict[str, Any]) -> None:
    counts = dict.fromkeys(TOPICS, 0)
    bad = []
    for topic, body, _ in list(sniffer.messages):
        name = topic.rsplit("/", 1)[-1]
        if body is None:
            continue
        counts[name] += 1
        bad += [
            f"{topic} #{body.get('headerId')}: {e}" for e in schema_errors(validators[name], body)
        ]
    assert bad == [], "\n".join(bad[:20])
    assert all(counts[t] > 0 for t in TOPICS), counts
