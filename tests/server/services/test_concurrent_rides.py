"""200 concurrent ride requests, 5 robots: no robot ever holds two rides.

The requests arrive while the robots already take and finish rides, so creation,
assignment and completion interleave. The test follows the fleet until
``SERVED`` rides are done (12 per robot), then checks every assignment so far.

On a loaded machine a link can time out (everything here shares one event loop)
and a ride goes back to the queue, later to another robot: a holding is read
from the audit (the robot named by the ``assigned`` row, until the ride is
re-queued or ends), never from the ride's robot at the end.
"""

from __future__ import annotations

import asyncio
import itertools
import re
from collections import defaultdict

import pytest
from server_kit import DatabaseTarget, running
from sqlalchemy import func, select

from harness.scripted_robot import Script
from protocol.hospital_map import HospitalMap
from server.db.models import AuditEntry, Ride

pytestmark = pytest.mark.e2e  # a fleet serving 200 rides

ROBOTS = ("r1", "r2", "r3", "r4", "r5")
RIDES = 200
SERVED = 60
ACTIVE = ["assigned", "to_pickup", "docking", "towing", "undocking", "stalled"]
RELEASES = {"queued", "completed", "failed", "cancelled"}  # the ride no longer holds a robot
Holding = tuple[int, int, int]  # (audit id of the assignment, audit id of its end, ride id)


def holdings(rows: list[AuditEntry]) -> tuple[dict[str, list[Holding]], dict[int, str | None]]:
    """Robot -> its holdings, from ride audit rows in id order; and each ride's robot now.

    A ride's robot now: the one holding it, the last one for a completed ride, none
    for a queued one.
    """
    held: dict[str, list[Holding]] = defaultdict(list)
    open_now: dict[int, tuple[str, int]] = {}
    robot_of: dict[int, str | None] = {}
    for row in rows:
        ride_id = int(row.entity_id)
        if row.to_status == "assigned":
            match = re.fullmatch(r"robot (\S+)", row.reason or "")
            assert match is not None, f"assignment row {row.id} names no robot: {row.reason!r}"
            assert ride_id not in open_now, f"ride {ride_id} assigned twice (row {row.id})"
            open_now[ride_id] = (match[1], row.id)
        elif row.to_status in RELEASES and ride_id in open_now:
            robot_id, start = open_now.pop(ride_id)
            held[robot_id].append((start, row.id, ride_id))
            robot_of[ride_id] = None if row.to_status == "queued" else robot_id
    end = rows[-1].id + 1  # still running: open to the end
    for ride_id, (robot_id, start) in open_now.items():
        held[robot_id].append((start, end, ride_id))
        robot_of[ride_id] = robot_id
    return held, robot_of


async def test_200_concurrent_requests_never_give_a_robot_two_rides(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=ROBOTS) as kit:
        for i, robot_id in enumerate(ROBOTS):
            await kit.agent(robot_id, x=3.0 + 3.0 * i, y=2.0, script=Script(step_s=0.002))
        trips = [("Lobby", "Ward A"), ("Depot", "Radiology"), ("Lobby", "Cardiology")]
        bodies = [
            {
                "pickup": trips[i % 3][0],
                "destination": trips[i % 3][1],
                "priority": "urgent" if i % 7 == 0 else "normal",
            }
            for i in range(RIDES)
        ]
        answers = await asyncio.gather(
            *(kit.http.post("/api/v1/rides", json=b, headers=kit.auth()) for b in bodies)
        )
        assert [a.status_code for a in answers] == [201] * RIDES
        ids = {a.json()["id"] for a in answers}
        assert len(ids) == RIDES

        overlaps: list[list[str]] = []
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 60.0
        while True:
            active = (
                await kit.http.get(
                    "/api/v1/rides", params={"status": ACTIVE, "limit": 200}, headers=kit.auth()
                )
            ).json()["items"]
            holders = [r["robot_id"] for r in active]
            if len(holders) != len(set(holders)):
                overlaps.append(holders)
            async with kit.dispatcher.db.read() as session:
                done = await session.scalar(
                    select(func.count()).select_from(Ride).where(Ride.status == "completed")
                )
            if done >= SERVED or loop.time() > deadline:
                break
            await asyncio.sleep(0.2)
        assert overlaps == []
        assert done >= SERVED

        # The fleet keeps going while we read: a ride whose audit grew between two reads of
        # the audit moved while its row was read, so it is left out of the robot comparison.
        ride_audit = select(AuditEntry).where(AuditEntry.entity == "ride").order_by(AuditEntry.id)
        async with kit.dispatcher.db.read() as session:
            rows = (await session.scalars(ride_audit)).all()
            rides = {r.id: r for r in (await session.scalars(select(Ride))).all()}
            seen = {row.id for row in rows}
            moving = {
                int(row.entity_id)
                for row in (await session.scalars(ride_audit)).all()
                if row.id not in seen
            }
        assert {str(i) for i in rides} == ids  # none lost, none added
        assert {r.status for r in rides.values()} <= {"queued", "completed", *ACTIVE}
        by_robot, robot_of = holdings(list(rows))
        assert set(by_robot) == set(ROBOTS)  # every robot worked, and only these
        for robot_id, intervals in by_robot.items():
            intervals.sort()
            for (_, end, first), (start, _, second) in itertools.pairwise(intervals):
                assert end < start, f"robot {robot_id} held rides {first} and {second} at once"
        for ride in rides.values():
            if ride.id not in moving:
                assert ride.robot_id == robot_of.get(ride.id), (ride.id, ride.status)
        assert len(moving) < RIDES // 4  # most rides are compared
        # Urgent first: once every request is in, no normal ride is assigned while an
        # urgent one waits (audit row ids order the events; a ride's first assignment).
        all_in = max(row.id for row in rows if row.to_status == "queued" and not row.from_status)
        assigned_at: dict[int, int] = {}
        for row in rows:
            if row.to_status == "assigned":
                assigned_at.setdefault(int(row.entity_id), row.id)
        never = rows[-1].id + 1
        for ride_id, at in assigned_at.items():
            if at < all_in or rides[ride_id].priority != "normal":
                continue
            for other in rides.values():
                if other.priority == "urgent":
                    assert assigned_at.get(other.id, never) < at, (ride_id, other.id)
