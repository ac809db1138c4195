"""End to end: two replicas on one PostgreSQL, a robot on MQTT beside one on a WebSocket, a kill -9.

Only the replica holding the lead runs the VDA 5050 bridge (docs/deployment.md).
Replica A leads and sends robot-b its ride over the broker; robot-a, linked to A
over a WebSocket, is given B's URL too. With both rides on their way, A is killed
with SIGKILL: B leads within 5 s, its bridge reads robot-b's running order back
from the database and follows the vehicle's states from where it stands, robot-a
moves its link to B, and both rides complete with each phase recorded once.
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
from e2e_kit import wait_for
from test_replicas_e2e import DONE, PHASES, TAKEOVER_S, Replicas, sql

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(600)]


@pytest.fixture
def replicas(tmp_path: Path) -> Iterator[Replicas]:
    try:
        sql(None, "SELECT 1")
    except Exception as exc:
        pytest.fail(f"PostgreSQL unreachable: {exc}")  # replicas need it; CI provides it
    fleet = Replicas(tmp_path, speed=4.0)
    interface = f"tf-{secrets.token_hex(4)}"
    fleet.use_broker(interface)  # both replicas: whichever leads runs the bridge
    try:
        fleet.make_tokens("staff", "admin", "viewer", robots=("robot-a", "robot-b"))
        yield fleet
    finally:
        fleet.stop_all()
        sql(None, f'DROP SCHEMA IF EXISTS "{fleet.schema}" CASCADE')
        clear_retained(
            [f"{interface}/v2/TowFleet/robot-b/{t}" for t in ("connection", "factsheet")]
        )


def test_an_mqtt_ride_and_a_websocket_ride_complete_through_the_leaders_kill_9(
    replicas: Replicas,
) -> None:
    fleet = replicas
    fleet.start_replica("A")
    fleet.start_replica("B")
    assert [fleet.ready(r)["fleet_loops"] for r in "AB"] == ["leader", "follower"]
    ids = {name: fleet.ready(name)["replica"] for name in "AB"}
    fleet.start_linked_agent("a", ["A", "B"])
    fleet.start_agent("b", transport="mqtt")
    fleet.use("B")  # every REST call on the replica that survives
    try:
        wait_for("both robots idle", lambda: {k: r["status"] for k, r in fleet.robots().items()}
                 == {"robot-a": "idle", "robot-b": "idle"}, timeout_s=120)  # fmt: skip
        rides = [fleet.create_ride("pickup-a", "dest-a"), fleet.create_ride("pickup-b", "dest-b")]
        wait_for("both rides docking or towing",
                 lambda: all(fleet.ride(r)["status"] in ("docking", "towing") for r in rides),
                 timeout_s=120, poll_s=0.2)  # fmt: skip
        killed_at = time.monotonic()
        fleet.kill("replica-A")
        wait_for("replica B to lead", lambda: fleet.ready("B")["fleet_loops"] == "leader",
                 timeout_s=TAKEOVER_S, poll_s=0.1)  # fmt: skip
        took_over_s = time.monotonic() - killed_at
        wait_for("both rides done", lambda: all(fleet.ride(r)["status"] in DONE for r in rides),
                 timeout_s=240, poll_s=0.3)  # fmt: skip
    except AssertionError:
        print(fleet.logs())
        raise
    print(f"replica B led {took_over_s:.2f} s after the kill")
    final = [fleet.ride(r) for r in rides]
    assert [(r["status"], r["failure_reason"]) for r in final] == [("completed", None)] * 2
    assert [r["robot_id"] for r in final] == ["robot-a", "robot-b"]
    for ride in final:  # assigned once, every phase once, in order, across the takeover
        phases = [e["to_status"] for e in ride["events"] if e["to_status"] != "stalled"]
        assert phases == PHASES, (ride["id"], phases)
    log_b = (fleet.folder / "replica-B.log").read_text()
    assert "robot robot-b: following order" in log_b  # B's bridge took up A's order
    takeovers = sql(fleet.schema, "SELECT entity_id, to_status, reason FROM audit_log "
                    "WHERE entity = 'replica' ORDER BY id")  # fmt: skip
    assert [(t["entity_id"], t["to_status"]) for t in takeovers][-1] == (ids["B"], "leader")
    assert f"taking over from replica {ids['A']}" in takeovers[-1]["reason"]
