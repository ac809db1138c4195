"""A chair parked 30 cm off its floor marks, end to end: the real dispatcher (uvicorn on
loopback, SQLite) and a real agent (full vision, control and depth docking) on a
simulated floor, in one event loop.

The robot measures the chair out of reach and holds; the ride shows ``docking_blocked``
with the measured offset in its API view, audit log and event stream. Staff move the
chair onto the marks (in the simulator) and retry docking over the API: the ride docks
and completes. Nobody retrying, the ride fails with the robot's reason at its limit.
"""

from __future__ import annotations

import asyncio
import json
import math
import re
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import pytest
from server_kit import DatabaseTarget, Kit, running
from websockets.asyncio.client import connect

from harness.fleet.sim_floor import SimFloor
from harness.rides.chairs import nominal_chair_pose
from protocol.agent_link import Order
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from robot_agent.agent import RobotAgent
from robot_agent.link_client import LinkClientSettings
from robot_agent.mission.settings import MissionSettings
from robot_agent.settings import AgentSettings

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

MODEL = "standard-18"
OFF_M = 0.30  # [m] the porter left the chair this far to one side of the marks
CORRIDOR = HospitalMap.model_validate(
    {
        "format_version": 1,
        "name": "docking-help corridor",
        "floor": {"size_m": [24.0, 12.0]},
        "lanes": [{"id": "red", "color": "red", "rgb": [200, 30, 40], "path": [[1, 6], [23, 6]]}],
        "stations": [
            {"name": "depot", "kind": "depot", "lane": "red",
             "pose": {"x": 3.0, "y": 6.0, "yaw_rad": 0.0}},
            {"name": "ward", "kind": "pickup", "lane": "red",
             "pose": {"x": 10.0, "y": 6.0, "yaw_rad": math.pi}},
            {"name": "xray", "kind": "destination", "lane": "red",
             "pose": {"x": 5.0, "y": 6.0, "yaw_rad": math.pi}},
            {"name": "charger", "kind": "charger", "lane": "red",
             "pose": {"x": 20.0, "y": 6.0, "yaw_rad": 0.0}},
        ],
        "fiducials": [
            {"id": 1, "x": 9.1, "y": 6.27, "yaw_rad": math.pi},
            {"id": 2, "x": 4.1, "y": 6.27, "yaw_rad": math.pi},
        ],
    }
)  # fmt: skip
MEASURED = re.compile(r"casters stand (\d+\.\d) cm to the patient's (?:left|right)")


class Floor:
    """The simulated floor with one robot; the porter parks each ride's chair off its marks."""

    def __init__(self) -> None:
        self.sim = SimFloor(CORRIDOR, seed=4, speed=4.0, chair_outliers=False)
        self.hw = self.sim.add_robot("tow-1", "depot")
        self.chair_id: str | None = None

    def marks(self) -> Pose2D:
        return nominal_chair_pose(CORRIDOR.station("ward").pose.pose(), MODEL)

    def park_off(self, order: Order) -> None:
        placements = self.sim.rides.placements
        if placements and placements[-1].chair_id != self.chair_id:
            self.chair_id = placements[-1].chair_id
            off = self.marks().compose(Pose2D(0.0, OFF_M, 0.0))
            self.sim.world.wheelchair(self.chair_id).pose = (off.x_m, off.y_m, off.yaw_rad)

    def onto_marks(self) -> None:
        assert self.chair_id is not None
        on = self.marks()
        self.sim.world.wheelchair(self.chair_id).pose = (on.x_m, on.y_m, on.yaw_rad)


@asynccontextmanager
async def fleet(tmp_path: Path, settings: MissionSettings) -> AsyncIterator[tuple[Kit, Floor]]:
    target = DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")
    async with running(target, CORRIDOR, agents=("tow-1",), heartbeat_timeout_s=5.0) as kit:
        floor = Floor()
        agent = RobotAgent(
            "tow-1", floor.hw, CORRIDOR, floor.sim.world.spec, dispatcher_url=kit.url,
            token=kit.tokens["tow-1"], settings=settings,
            agent=AgentSettings(control_rate_hz=50.0, camera_rate_hz=30.0),
            link=LinkClientSettings(state_rate_hz=4.0, backoff_max_s=1.0),
        )  # fmt: skip
        floor.sim.attach(agent)
        agent.order_listeners.append(floor.park_off)  # after the floor placed the chair
        task = asyncio.create_task(agent.run(floor.sim))
        try:
            await kit.until(lambda: kit.robot_status("tow-1") == "idle", timeout_s=30.0)
            yield kit, floor
        finally:
            agent.stop()
            await asyncio.wait_for(task, 10.0)


async def ride_where(kit: Kit, ride_id: str, check: Any, what: str, timeout_s: float) -> Any:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while True:
        ride = await kit.ride(ride_id)
        if check(ride):
            return ride
        if ride["status"] in ("failed", "cancelled") or loop.time() > deadline:
            raise AssertionError(f"waiting for {what}: ride is {ride['status']}: {ride}")
        await asyncio.sleep(0.2)


async def test_a_chair_30_cm_off_waits_for_staff_and_docks_after_the_retry(
    tmp_path: Path,
) -> None:
    async with fleet(tmp_path, MissionSettings()) as (kit, floor):
        updates: list[dict[str, Any]] = []
        url = f"{kit.ws_url}/api/v1/events?types=ride.updated&token={kit.tokens['staff']}"
        async with connect(url, proxy=None) as stream:
            listening = asyncio.create_task(collect(stream, updates))
            ride = await kit.request_ride("ward", "xray", wheelchair_model=MODEL)
            blocked = await ride_where(kit, ride["id"], reported,
                                       "the robot's report", timeout_s=300.0)  # fmt: skip
            report = blocked["docking_blocked"]
            await streamed(updates, report, timeout_s=10.0)
            listening.cancel()
        assert blocked["status"] == "docking", blocked
        found = MEASURED.search(report)
        assert found is not None, report
        assert float(found.group(1)) == pytest.approx(OFF_M * 100.0, abs=3.0)
        assert report.endswith("move it onto the marks, then retry docking")
        waits = [e for e in blocked["events"] if e["reason"] and "waits for staff" in e["reason"]]
        assert [(e["from_status"], e["to_status"]) for e in waits] == [("docking", "docking")]
        assert waits[0]["reason"] == f"docking waits for staff at ward: {report}"
        assert report in [u["data"]["docking_blocked"] for u in updates]
        assert floor.sim.world.truth.towed_chair("tow-1") is None  # it never backed on blind

        floor.onto_marks()
        r = await kit.http.post(f"/api/v1/rides/{ride['id']}/retry-docking", headers=kit.auth())
        assert r.status_code == 200, r.text
        done = await ride_where(kit, ride["id"], lambda r: r["status"] == "completed",
                                "the ride completed", timeout_s=300.0)  # fmt: skip
        phases = [e["to_status"] for e in done["events"]]
        assert phases == ["queued", "assigned", "to_pickup", "docking", "docking", "docking",
                          "towing", "undocking", "completed"], phases  # fmt: skip
        assert done["docking_blocked"] is None and done["failure_reason"] is None
        delivered = nominal_chair_pose(CORRIDOR.station("xray").pose.pose(), MODEL)
        chairs = floor.sim.world.chair_ids
        assert floor.chair_id not in chairs or (
            floor.sim.world.truth.chair_pose(floor.chair_id).distance_to(delivered) < 0.05
        )


def reported(ride: dict[str, Any]) -> bool:
    """The report in the ride's view and in its audit log. The view's field can come first:
    the robot's states carry the same warning (``chair_out_of_reach``) as its
    ``dock_blocked`` event, and a state can be applied before the event's audit row is
    committed; a loaded run saw the field with no audit row yet."""
    return bool(ride["docking_blocked"]) and any(
        "waits for staff" in (e["reason"] or "") for e in ride["events"]
    )


async def collect(stream: Any, into: list[dict[str, Any]]) -> None:
    async for raw in stream:
        into.append(json.loads(raw))


async def streamed(updates: list[dict[str, Any]], report: str, *, timeout_s: float) -> None:
    """Wait for ``report`` in a ``ride.updated`` event. The stream sends after the commit
    that REST already shows, so a poll that sees the report can be ahead of the event:
    cancelling the listener at once could lose it (more likely the more loaded the machine)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while report not in [u["data"]["docking_blocked"] for u in updates]:
        if loop.time() > deadline:
            seen = [u["data"]["docking_blocked"] for u in updates]
            raise AssertionError(f"no ride.updated with {report!r} in {timeout_s} s: {seen}")
        await asyncio.sleep(0.05)


async def test_a_chair_nobody_moves_fails_the_ride_with_the_reason_at_the_limit(
    tmp_path: Path,
) -> None:
    async with fleet(tmp_path, MissionSettings(dock_help_timeout_s=20.0)) as (kit, _floor):
        ride = await kit.request_ride("ward", "xray", wheelchair_model=MODEL)
        blocked = await ride_where(kit, ride["id"], lambda r: r["docking_blocked"],
                                   "the robot's report", timeout_s=300.0)  # fmt: skip
        failed = await ride_where(kit, ride["id"], lambda r: r["status"] == "failed",
                                  "the ride failed", timeout_s=120.0)  # fmt: skip
        reason = failed["failure_reason"]
        assert reason.startswith("docking failed at ward: docking failed: chair out of reach")
        assert reason.endswith("then retry docking; no retry within 20 s"), reason
        assert blocked["docking_blocked"] in reason
        assert failed["docking_blocked"] is None
        r = await kit.http.post(f"/api/v1/rides/{ride['id']}/retry-docking", headers=kit.auth())
        assert r.status_code == 409
        assert r.json()["message"] == (
            f"ride {ride['id']} is failed: only a ride whose docking waits for staff can "
            "retry docking"
        )
