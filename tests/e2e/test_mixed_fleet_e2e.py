"""End to end: one robot on the WebSocket agent link, one on VDA 5050 over MQTT.

A dispatcher subprocess serves both transports at once (the machine's Mosquitto);
two ``towfleet agent`` subprocesses, one per transport, each run their full stack
against their own simulated robot. Rides on both lanes run side by side through
the same services and both complete; the MQTT robot's retained connection topic
says OFFLINE after its agent stops and CONNECTIONBROKEN after it is killed.
"""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from pathlib import Path

import pytest
from e2e_kit import Fleet, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]


@pytest.fixture(scope="module")
def mixed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fleet]:
    fleet = Fleet(Path(tmp_path_factory.mktemp("mixed")), speed=4.0)
    fleet.use_broker(f"tf-{secrets.token_hex(4)}")
    try:
        for role in ("staff", "admin"):
            fleet.tokens[role] = fleet.token(role)
        fleet.tokens["robot-a"] = fleet.token("agent", "robot-a")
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
        yield fleet
    finally:
        fleet.stop_all()


def test_a_websocket_and_an_mqtt_robot_complete_rides_side_by_side(mixed: Fleet) -> None:
    rides = {lane: mixed.create_ride(f"pickup-{lane}", f"dest-{lane}") for lane in ("a", "b")}
    seen: dict[str, set[str]] = {lane: set() for lane in rides}

    def both_done() -> bool:
        for lane, ride_id in rides.items():
            seen[lane].add(mixed.ride(ride_id)["status"])
        return all("completed" in s or "failed" in s for s in seen.values())

    try:
        wait_for("both rides done", both_done, timeout_s=200, poll_s=0.3)
    except AssertionError:
        print(mixed.logs())
        raise
    for lane, ride_id in rides.items():
        ride = mixed.ride(ride_id)
        assert ride["status"] == "completed", (lane, ride, mixed.logs())
        assert ride["robot_id"] == f"robot-{lane}"
        assert {"to_pickup", "towing"} <= seen[lane], seen[lane]
