"""End to end: a dispatcher killed mid-ride comes back and follows its MQTT robot's order.

A VDA 5050 vehicle reports progress only in its state, against the order it was
sent; the restarted dispatcher's bridge reads that order back from the database
(``vda_orders``), so the ride goes on from where the robot stands and completes,
each phase recorded once. The same holds for a replica taking over the lead
(docs/deployment.md): it starts its bridge the same way.
"""

from __future__ import annotations

import secrets
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from broker_sniffer import clear_retained

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
from e2e_kit import Fleet, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]
PHASES = ["queued", "assigned", "to_pickup", "docking", "towing", "undocking", "completed"]


@pytest.fixture
def fleet(tmp_path: Path) -> Iterator[Fleet]:
    # short lanes: the test is about the restart, not the drive
    fleet = Fleet(tmp_path, speed=4.0, pickup_x_m=16.0, dest_x_m=9.0)
    interface = f"tf-{secrets.token_hex(4)}"
    fleet.use_broker(interface)
    try:
        fleet.make_tokens("staff", "admin")
        fleet.start_dispatcher()
        fleet.start_agent("b", transport="mqtt")
        wait_for("robot-b idle", lambda: fleet.robots().get("robot-b", {}).get("status") == "idle",
                 timeout_s=90)  # fmt: skip
        yield fleet
    finally:
        fleet.stop_all()
        clear_retained(
            [f"{interface}/v2/TowFleet/robot-b/{t}" for t in ("connection", "factsheet")]
        )


def test_a_ride_on_mqtt_completes_through_a_dispatcher_kill_9(fleet: Fleet) -> None:
    ride = fleet.create_ride("pickup-b", "dest-b")
    try:
        wait_for("the ride docking or towing",
                 lambda: fleet.ride(ride)["status"] in ("docking", "towing"),
                 timeout_s=120, poll_s=0.2)  # fmt: skip
        fleet.kill("dispatcher")  # SIGKILL: the bridge's tracking of the order is gone
        time.sleep(1.0)  # the robot drives on without a dispatcher
        fleet.start_dispatcher()
        wait_for("the ride done",
                 lambda: fleet.ride(ride)["status"] in ("completed", "failed", "cancelled"),
                 timeout_s=150, poll_s=0.3)  # fmt: skip
    except AssertionError:
        print(fleet.logs())
        raise
    done = fleet.ride(ride)
    assert (done["status"], done["failure_reason"]) == ("completed", None)
    phases = [e["to_status"] for e in done["events"] if e["to_status"] != "stalled"]
    assert phases == PHASES
    assert "following order" in (fleet.folder / "dispatcher.log").read_text()
