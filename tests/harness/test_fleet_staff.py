"""``bench fleet``'s staff and agent stepping, against a fake dispatcher and fake agents."""

from __future__ import annotations

import json
import threading
from typing import Any, cast

import httpx
import pytest

from harness.fleet.shard import AgentStepper
from harness.fleet.staff import FleetStaff
from maps import DEMO_HOSPITAL as DEMO_MAP
from protocol.hospital_map import HospitalMap, load_map
from robot_agent.agent import RobotAgent


class FakeDispatcher:
    """Rides created by POST and listed by status, as ``/api/v1/rides`` does."""

    def __init__(self) -> None:
        self.rides: dict[str, dict[str, str]] = {}

    def handle(self, request: httpx.Request) -> httpx.Response:
        if request.method == "POST":
            ride_id = str(len(self.rides) + 1)
            body = json.loads(request.content)
            self.rides[ride_id] = {"id": ride_id, "status": "queued", **body}
            return httpx.Response(201, json=self.rides[ride_id])
        wanted = set(request.url.params.get_list("status"))
        items = [r for r in self.rides.values() if r["status"] in wanted]
        return httpx.Response(200, json={"items": items, "next_cursor": None})

    def set_status(self, status: str, pickup: str | None = None) -> None:
        for ride in self.rides.values():
            if pickup is None or ride["pickup"] == pickup:
                ride["status"] = status


@pytest.fixture(scope="module")
def hospital() -> HospitalMap:
    return load_map(DEMO_MAP)


def staff_for(dispatcher: FakeDispatcher, hospital: HospitalMap, robots: int) -> FleetStaff:
    client = httpx.AsyncClient(
        transport=httpx.MockTransport(dispatcher.handle), base_url="http://fleet"
    )
    return FleetStaff(client, hospital, robots=robots, seed=1)


async def test_one_waiting_chair_per_pickup_until_its_ride_has_left(
    hospital: HospitalMap,
) -> None:
    fake = FakeDispatcher()
    pickups = sum(s.kind == "pickup" for s in hospital.stations)
    staff = staff_for(fake, hospital, robots=2 * pickups)
    await staff.refill()
    assert len(fake.rides) == pickups  # every pickup has a chair waiting
    fake.set_status("docking")
    await staff.refill()
    assert len(fake.rides) == pickups  # still at their pickups: no second chair
    fake.set_status("towing")
    await staff.refill()
    assert len(fake.rides) == pickups  # the towed chair clears the pad first
    await staff.refill()
    assert len(fake.rides) == 2 * pickups  # then the next chair waits at every pickup
    assert staff.ride_ids == [str(i + 1) for i in range(2 * pickups)]


async def test_no_more_open_rides_than_robots(hospital: HospitalMap) -> None:
    fake = FakeDispatcher()
    pickups = sum(s.kind == "pickup" for s in hospital.stations)
    staff = staff_for(fake, hospital, robots=pickups + 2)
    await staff.refill()
    fake.set_status("towing")
    await staff.refill()
    await staff.refill()
    assert len(fake.rides) == pickups + 2  # one ride per robot: all towing, 2 waiting
    fake.set_status("completed")
    await staff.refill()
    assert sum(r["status"] == "queued" for r in fake.rides.values()) == len(staff.pickups)


class FakeAgent:
    """Logs its steps; the first ``meet.parties`` steps wait for each other at ``meet``, so
    they pass only if that many threads step agents at the same time."""

    def __init__(self, log: list[tuple[str, int, str]], meet: threading.Barrier) -> None:
        self.log = log
        self.meet = meet
        self.steps = 0

    def step(self) -> None:
        self.steps += 1
        self.log.append(("step", id(self), threading.current_thread().name))
        if len(self.log) <= self.meet.parties:
            self.meet.wait(timeout=10.0)

    def flush_events(self) -> None:
        self.log.append(("flush", id(self), threading.current_thread().name))


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_every_agent_steps_once_then_flushes_on_the_caller_thread(threads: int) -> None:
    log: list[tuple[str, int, str]] = []
    meet = threading.Barrier(threads)
    agents = [FakeAgent(log, meet) for _ in range(7)]
    stepper = AgentStepper(cast(list[RobotAgent], cast(Any, agents)), threads)
    try:
        stepper.step()
        stepper.step()
    finally:
        stepper.close()
    assert [a.steps for a in agents] == [2] * 7
    first = log[: len(log) // 2]
    steps = [e for e in first if e[0] == "step"]
    flushes = [e for e in first if e[0] == "flush"]
    assert first[: len(steps)] == steps  # every step before any flush
    assert {e[1] for e in steps} == {id(a) for a in agents}
    assert {e[2] for e in flushes} == {threading.current_thread().name}
    workers = {e[2] for e in steps}
    assert len(workers) == threads  # the caller and threads - 1 workers each took agents
    assert threading.current_thread().name in workers
