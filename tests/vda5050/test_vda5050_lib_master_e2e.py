"""vda-5050-lib's master control (an implementation nobody here wrote) drives a TowFleet agent.

``towfleet agent --transport mqtt`` runs its full stack against a simulated robot on
the machine's Mosquitto; tests/vda5050/js/master_control.js, the library's
``MasterController``, sends it an order in the standard's own vocabulary (node
positions at three stations, ``pick`` at the pickup and ``drop`` at the
destination) in two parts, the destination first held back in the horizon and
then released by an order update that begins at the pickup, as the standard
stitches orders, and instant actions (startPause, stopPause, stateRequest,
factsheetRequest). The agent plans the lanes on its map, docks, tows and undocks
on the simulated floor; the library sees every node traversed, every action
FINISHED, the order processed without error, and accepts every state.
"""

from __future__ import annotations

import json
import os
import secrets
import subprocess
import sys
from pathlib import Path

import pytest
from broker_sniffer import clear_retained

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
from e2e_kit import MQTT_URL, TOWFLEET, Fleet

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]
JS = Path(__file__).resolve().parent / "js"
ROBOT = "tow-b"


def test_the_library_master_control_runs_a_towfleet_agent(tmp_path: Path, vda_lib: Path) -> None:
    fleet = Fleet(tmp_path, speed=6.0)  # only for its map and environment: no dispatcher here
    interface = f"tf-{secrets.token_hex(4)}"
    log = (tmp_path / "agent.log").open("ab")
    agent = subprocess.Popen(
        [*TOWFLEET, "agent", "--transport", "mqtt", "--broker", MQTT_URL, "--vda-interface",
         interface, "--vda-version", "2.0.0", "--robot-id", ROBOT, "--map", str(fleet.map_path),
         "--start", "depot-b", "--speed", "6", "--seed", "7", "--careful-porters"],
        env=fleet.env, stdout=log, stderr=subprocess.STDOUT,
    )  # fmt: skip
    scenario = {"mapId": "e2e floor", "nodes": [
        {"nodeId": "depot-b", "x": 3.0, "y": 7.0},
        {"nodeId": "pickup-b", "x": 30.0, "y": 7.0, "action": "pick"},
        {"nodeId": "dest-b", "x": 15.0, "y": 7.0, "action": "drop"},
    ], "horizonFrom": 2}  # fmt: skip
    try:
        done = subprocess.run(
            ["node", str(JS / "master_control.js"), MQTT_URL, interface, "TowFleet", ROBOT,
             json.dumps(scenario)],
            env={**os.environ, "NODE_PATH": str(vda_lib / "node_modules")},
            capture_output=True, text=True, timeout=150,
        )  # fmt: skip
    finally:
        agent.terminate()
        agent.wait(timeout=30)
        clear_retained(
            [f"{interface}/v2/TowFleet/{ROBOT}/{t}" for t in ("connection", "factsheet")]
        )
    lines = [json.loads(x) for x in done.stdout.splitlines() if x.startswith("{")]
    summaries = [x["summary"] for x in lines if "summary" in x]
    agent_log = (tmp_path / "agent.log").read_text()[-3000:]
    assert done.returncode == 0 and summaries, (done.stdout[-3000:], done.stderr[-2000:], agent_log)
    s = summaries[0]
    assert s["processed"] == {"error": None, "byCancelation": False, "active": False}, s
    # the base (to the pickup) first: the robot docks there and waits for the update,
    # with the destination still in its horizon
    assert s["baseProcessed"] == {
        "lastNodeId": "pickup-b",
        "driving": False,
        "horizon": [["dest-b", False]],
    }, s
    # the update goes on from the pickup: each node traversed once, none driven again
    assert s["traversed"] == ["depot-b", "pickup-b", "dest-b"], s
    assert s["actions"] == {"pick-1": "FINISHED", "drop-2": "FINISHED"}, s
    assert s["instant"] == {"startPause": "FINISHED", "stopPause": "FINISHED",
                            "stateRequest": "FINISHED", "factsheetRequest": "FINISHED"}, s  # fmt: skip
    assert s["statesInvalid"] == [] and s["statesValid"] >= 10, s
    assert s["factsheets"] >= 2, s  # one on connecting, one on request
