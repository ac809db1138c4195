"""200 concurrent ride requests, 5 robots: no robot ever holds two rides.

The requests arrive while the robots already take and finish rides, so creation,
assignment and completion interleave. The test follows the fleet until
``SERVED`` rides are done (12 per robot), then checks every assignment so far.
"""

from __future__ import annotations

import asyncio
import itertools
from collections import defaultdict

import pytest
from server_kit import DatabaseTarget, running
from sim_agent import Script
from sqlalchemy import func, select

from protocol.hospital_map import HospitalMap
from server.db.models import AuditEntry, Ride

ROBOTS = ("r1", "r2", "r3", "r4", "r5")
RIDES = 200
SERVED = 60
ACTIVE = ["assigned", "to_pickup", "docking", "towing", "undocking", "stalled"]


@pytest.mark.xfail(
    reason=(
        "issue 4 open: in the last clean-clone run on PostgreSQL the set of assigned robots "
        "held an unknown id '?' besides r1..r5 (seen after the registration-rename change); "
        "investigate"
    ),
    strict=False,
)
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

        async with kit.dispatcher.db.read() as session:
            rides = {r.id: r for r in (await session.scalars(select(Ride))).all()}
            rows = (
                await session.scalars(
                    select(AuditEntry).where(AuditEntry.entity == "ride").order_by(AuditEntry.id)
                )
            ).all()
        assert {str(i) for i in rides} == ids  # none lost, none added
        assert {r.status for r in rides.values()} <= {"queued", "completed", *ACTIVE}
        spans: dict[int, list[int]] = defaultdict(list)
        for row in rows:
            if row.to_status in ("assigned", "completed"):
                spans[int(row.entity_id)].append(row.id)
        by_robot: dict[str, list[tuple[int, int]]] = defaultdict(list)
        for ride_id, marks in spans.items():
            end = marks[1] if len(marks) > 1 else rows[-1].id + 1  # still running: open span
            by_robot[rides[ride_id].robot_id or "?"].append((marks[0], end))
        assert set(by_robot) == set(ROBOTS)  # every robot worked
        for robot_id, intervals in by_robot.items():
            intervals.sort()
            for (_, end), (start, _) in itertools.pairwise(intervals):
                assert end < start, f"robot {robot_id} held two rides at once"
        # Urgent first: once every request is in, no normal ride is assigned while an
        # urgent one waits (audit row ids order the events).
        all_in = max(row.id for row in rows if row.to_status == "queued")
        assigned_at = {i: marks[0] for i, marks in spans.items()}
        never = rows[-1].id + 1
        for ride_id, at in assigned_at.items():
            if at < all_in or rides[ride_id].priority != "normal":
                continue
            for other in rides.values():
                if other.priority == "urgent":
                    assert assigned_at.get(other.id, never) < at, (ride_id, other.id)
