"""vda-5050-lib's virtual vehicle (an implementation nobody here wrote) as a TowFleet robot.

A dispatcher subprocess serves VDA 5050 on the machine's Mosquitto; the library's
``AgvController`` with its ``VirtualAgvAdapter`` (tests/vda5050/js/virtual_vehicle.js,
extended only by TowFleet's documented action types) connects as robot ``vv-b``.
TowFleet's orders for a ride reach it, it drives them to the end, and the dispatcher
follows it through its state messages alone: the ride completes. Pausing stops it
(``startPause``: ``paused`` and not ``driving`` in its state) until resumed; a
cancelled ride's ``cancelOrder`` clears its order; killing it (no goodbye) leaves its
last will, CONNECTIONBROKEN, and the dispatcher takes the robot offline.
"""

from __future__ import annotations

import math
import os
import secrets
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from broker_sniffer import Sniffer, clear_retained

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
from e2e_kit import MQTT_URL, Fleet, wait_for

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]
JS = Path(__file__).resolve().parent / "js"
ROBOT = "vv-b"


class Vehicle:
    def __init__(self, lib: Path, interface: str, folder: Path) -> None:
        self.log = (folder / "virtual_vehicle.log").open("ab")
        env = {**os.environ, "NODE_PATH": str(lib / "node_modules")}
        args = ["node", str(JS / "virtual_vehicle.js"), MQTT_URL, interface, "ACME", ROBOT,
                "3.0", "7.0", "0", "e2e floor", "4"]  # fmt: skip
        self.proc = subprocess.Popen(args, env=env, stdout=self.log, stderr=subprocess.STDOUT)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)


@pytest.fixture(scope="module")
def setup(
    tmp_path_factory: pytest.TempPathFactory, vda_lib: Path
) -> Iterator[tuple[Fleet, Sniffer, Vehicle]]:
    folder = Path(tmp_path_factory.mktemp("vlib"))
    fleet = Fleet(folder, speed=4.0)
    interface = f"tf-{secrets.token_hex(4)}"
    fleet.use_broker(interface)
    sniffer = Sniffer(f"{interface}/#")
    vehicle = None
    try:
        fleet.make_tokens("staff", "admin")
        fleet.start_dispatcher()
        vehicle = Vehicle(vda_lib, interface, folder)
        wait_for("the virtual vehicle idle", lambda: _robot(fleet).get("status") == "idle"
                 and _robot(fleet).get("connected") is True, timeout_s=30)  # fmt: skip
        yield fleet, sniffer, vehicle
    finally:
        if vehicle is not None:
            vehicle.kill()
        fleet.stop_all()
        sniffer.close()
        clear_retained([f"{interface}/v2/ACME/{ROBOT}/{t}" for t in ("connection", "factsheet")])


def _robot(fleet: Fleet) -> dict[str, Any]:
    return fleet.robots().get(ROBOT, {})


def _post(fleet: Fleet, path: str, role: str = "admin") -> None:
    r = httpx.post(f"{fleet.url}/api/v1/{path}",
                   headers={"Authorization": f"Bearer {fleet.tokens[role]}"}, timeout=10)  # fmt: skip
    assert r.status_code == 200, r.text


def _ride_order(sniffer: Sniffer, ride: str) -> dict[str, Any]:
    """The last order the dispatcher sent for ``ride`` (its ids read ``ride-ID-RANDOM``)."""
    return [o for o in sniffer.of("order") if o["orderId"].startswith(f"ride-{ride}-")][-1]


def _last_state(sniffer: Sniffer) -> dict[str, Any]:
    states = sniffer.of("state")
    return states[-1] if states else {}


def test_pause_stops_it_and_a_cancel_clears_its_order(
    setup: tuple[Fleet, Sniffer, Vehicle],
) -> None:
    fleet, sniffer, _ = setup
    ride = fleet.create_ride("pickup-b", "dest-b")
    wait_for("driving to the pickup", lambda: fleet.ride(ride)["status"] == "to_pickup",
             timeout_s=30, poll_s=0.1)  # fmt: skip
    _post(fleet, f"robots/{ROBOT}/pause")
    sniffer.wait_for("paused", lambda: _last_state(sniffer).get("paused") is True, timeout_s=10)
    time.sleep(1.0)
    x0 = _last_state(sniffer)["agvPosition"]["x"]
    time.sleep(1.0)
    assert _last_state(sniffer)["driving"] is False
    assert _last_state(sniffer)["agvPosition"]["x"] == pytest.approx(x0, abs=1e-6)
    _post(fleet, f"robots/{ROBOT}/resume")
    sniffer.wait_for("driving again", lambda: _last_state(sniffer).get("driving") is True,
                     timeout_s=10)  # fmt: skip
    order_id = _ride_order(sniffer, ride)["orderId"]
    _post(fleet, f"rides/{ride}/cancel", role="staff")
    sniffer.wait_for("its order cleared", lambda: _last_state(sniffer).get("orderId") == order_id
                     and _last_state(sniffer).get("nodeStates") == []
                     and not _last_state(sniffer).get("driving"), timeout_s=15)  # fmt: skip
    cancels = [a for s in sniffer.of("state") for a in s["actionStates"]
               if a.get("actionType") == "cancelOrder"]  # fmt: skip
    assert cancels and cancels[-1]["actionStatus"] == "FINISHED"
    assert fleet.ride(ride)["status"] == "cancelled"


def test_the_virtual_vehicle_drives_a_ride_to_completed(
    setup: tuple[Fleet, Sniffer, Vehicle],
) -> None:
    fleet, sniffer, _ = setup
    ride = fleet.create_ride("pickup-b", "dest-b")
    seen: set[str] = set()

    def done() -> bool:
        seen.add(fleet.ride(ride)["status"])
        return fleet.ride(ride)["status"] in ("completed", "failed", "cancelled")

    wait_for("the ride done", done, timeout_s=60, poll_s=0.3)
    assert fleet.ride(ride)["status"] == "completed", (fleet.ride(ride), fleet.logs())
    assert {"to_pickup", "towing"} <= seen
    order = _ride_order(sniffer, ride)
    finished = {a["actionId"]: a["actionStatus"] for s in sniffer.of("state")
                if s["orderId"] == order["orderId"] for a in s["actionStates"]}  # fmt: skip
    node_actions = [a["actionId"] for n in order["nodes"] for a in n["actions"]]
    assert [finished[a] for a in node_actions] == ["FINISHED", "FINISHED"]
    end = order["nodes"][-1]["nodePosition"]
    wait_for("the robot back idle", lambda: _robot(fleet)["status"] == "idle", timeout_s=30)
    states = [s for s in sniffer.of("state") if s["orderId"] == order["orderId"]]
    last = states[-1]["agvPosition"]
    assert math.hypot(last["x"] - end["x"], last["y"] - end["y"]) < 0.5


def test_its_last_will_takes_it_offline(setup: tuple[Fleet, Sniffer, Vehicle]) -> None:
    fleet, sniffer, vehicle = setup
    wait_for("connected", lambda: _robot(fleet)["connected"] is True, timeout_s=20)
    vehicle.kill()  # no goodbye: the broker publishes the will after 1.5 keepalives (3 s)
    sniffer.wait_for("CONNECTIONBROKEN", lambda: (sniffer.of("connection") or [{}])[-1]
                     .get("connectionState") == "CONNECTIONBROKEN", timeout_s=15)  # fmt: skip
    wait_for("offline", lambda: _robot(fleet)["connected"] is False, timeout_s=10, poll_s=0.2)
