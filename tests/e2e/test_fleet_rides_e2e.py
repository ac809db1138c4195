"""End to end: a dispatcher subprocess on SQLite and three agent subprocesses on loopback.

Staff create rides over HTTP; every agent runs its full stack against its own
simulated robot, faster than real time. The dispatcher is killed with SIGKILL
mid-ride and restarted: every ride still completes, and every robot drives
back to its depot. Then one agent is killed mid-tow: its ride stalls (a patient
on board is never re-queued) and fails with a reason after STALL_FAIL_S, its
robot shows offline, and the other robots carry on.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path

import pytest
from e2e_kit import DEPOT_X_M, LANES, STALL_FAIL_S, Fleet, wait_for

# Generous waits: on a machine loaded far past its two cores the paced agents fall
# behind real time (a ride takes longer, its outcome is the same); quiet, the
# file takes under 3 minutes (it took about 3 on 30 m lanes).
pytestmark = [
    pytest.mark.e2e,
    pytest.mark.timeout(900),
]  # subprocess dispatchers and agents, a fleet
DONE = ("completed", "failed", "cancelled")


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Fleet]:
    # short lanes: the tests are about the crashes and the stall, not the drive
    fleet = Fleet(Path(tmp_path_factory.mktemp("e2e")), speed=4.0, pickup_x_m=16.0, dest_x_m=9.0)
    try:
        fleet.tokens["staff"] = fleet.token("staff")  # ``towfleet tokens create`` as shipped
        fleet.make_tokens("admin", robots=tuple(f"robot-{lane}" for lane in LANES))
        fleet.start_dispatcher()
        for lane in LANES:
            fleet.start_agent(lane)
        wait_for(
            "three idle robots",
            lambda: [r["status"] for r in fleet.robots().values()] == ["idle"] * 3,
            timeout_s=90,
        )
        yield fleet
    finally:
        fleet.stop_all()


def statuses(fleet: Fleet, rides: list[str]) -> list[str]:
    return [fleet.ride(r)["status"] for r in rides]


def test_five_rides_complete_through_a_dispatcher_crash(fleet: Fleet) -> None:
    lanes = ["a", "b", "c", "a", "b"]
    rides = [fleet.create_ride(f"pickup-{x}", f"dest-{x}") for x in lanes]
    try:
        wait_for("a ride towing", lambda: "towing" in statuses(fleet, rides), timeout_s=240)
        fleet.kill("dispatcher")  # SIGKILL: no shutdown, no goodbye
        time.sleep(2.0)  # the agents keep driving their orders without a dispatcher
        fleet.start_dispatcher()
        wait_for(
            "all five rides done",
            lambda: all(s in DONE for s in statuses(fleet, rides)),
            timeout_s=360,
        )
    except AssertionError:
        print(fleet.logs())
        raise
    final = [fleet.ride(r) for r in rides]
    assert [r["status"] for r in final] == ["completed"] * 5, [
        (r["status"], r["failure_reason"]) for r in final
    ]
    assert [r["robot_id"] for r in final] == [f"robot-{x}" for x in lanes]
    # each ride went through every phase, recorded once, in order
    for ride in (fleet.ride(r) for r in rides):
        phases = [e["to_status"] for e in ride["events"] if e["to_status"] != "stalled"]
        assert phases == ["queued", "assigned", "to_pickup", "docking", "towing",
                          "undocking", "completed"], phases  # fmt: skip
    # after its last ride every robot drives home to its depot, idle on the way
    try:
        wait_for("every robot back at its depot", lambda: all_home(fleet), timeout_s=120)
    except AssertionError:
        print(fleet.robots())
        raise


def all_home(fleet: Fleet) -> bool:
    robots = fleet.robots()
    return all(
        robots[f"robot-{x}"]["status"] == "idle"
        and abs(robots[f"robot-{x}"]["pose"]["x"] - DEPOT_X_M) < 0.5
        and abs(robots[f"robot-{x}"]["pose"]["y"] - y) < 0.3
        for x, y in LANES.items()
    )


def test_a_killed_agent_stalls_its_ride_and_the_others_carry_on(
    fleet: Fleet,
) -> None:
    wait_for(
        "idle robots",
        lambda: all(r["status"] == "idle" for r in fleet.robots().values()),
        timeout_s=120,
    )
    rides = {x: fleet.create_ride(f"pickup-{x}", f"dest-{x}") for x in LANES}
    wait_for("robot-a towing", lambda: fleet.ride(rides["a"])["status"] == "towing", timeout_s=240)
    fleet.kill("robot-a")
    wait_for(
        "the ride stalled", lambda: fleet.ride(rides["a"])["status"] == "stalled", timeout_s=30
    )
    wait_for(
        "robot-a offline", lambda: fleet.robots()["robot-a"]["status"] == "offline", timeout_s=10
    )
    assert not fleet.robots()["robot-a"]["connected"]
    wait_for(
        "the others done",
        lambda: all(fleet.ride(rides[x])["status"] in DONE for x in ("b", "c")),
        timeout_s=300,
    )
    others = [fleet.ride(rides[x]) for x in ("b", "c")]
    assert [r["status"] for r in others] == ["completed", "completed"], [
        r["failure_reason"] for r in others
    ]
    # the ride with the patient stays stalled: nobody re-queues a patient on board
    # (it fails STALL_FAIL_S after the stall, checked with the audit times below)
    after = after_stall(fleet.ride(rides["a"]))
    assert [e["to_status"] for e in after] in ([], ["failed"]), after
    fleet.stalled_ride = rides["a"]  # type: ignore[attr-defined]


def after_stall(ride: dict[str, object]) -> list[dict[str, str]]:
    events: list[dict[str, str]] = ride["events"]  # type: ignore[assignment]
    stalls = [i for i, e in enumerate(events) if e["to_status"] == "stalled"]
    assert stalls, [e["to_status"] for e in events]
    return events[stalls[-1] + 1 :]


def at(event: dict[str, str]) -> datetime:
    return datetime.fromisoformat(event["at"])


def test_the_stalled_towing_ride_fails_with_a_reason(fleet: Fleet) -> None:
    ride_id = getattr(fleet, "stalled_ride", None)
    assert ride_id is not None, "runs after the killed-agent test"
    wait_for("the stalled ride failed", lambda: fleet.ride(ride_id)["status"] == "failed",
             timeout_s=STALL_FAIL_S + 30)  # fmt: skip
    ride = fleet.ride(ride_id)
    reason = ride["failure_reason"] or ""
    assert "robot robot-a silent for" in reason and "staff must attend the patient" in reason
    events = ride["events"]
    stalled = next(e for e in reversed(events) if e["to_status"] == "stalled")
    assert [e["to_status"] for e in after_stall(ride)] == ["failed"]
    waited_s = (at(events[-1]) - at(stalled)).total_seconds()
    assert STALL_FAIL_S <= waited_s < STALL_FAIL_S + 10, waited_s
