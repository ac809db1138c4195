"""The in-process event bus behind WS /api/v1/events."""

from __future__ import annotations

import asyncio

from server.services.event_bus import EventBus


async def _take(sub, n: int) -> list:  # type: ignore[no-untyped-def]
    out = []
    async for event in sub:
        out.append(event)
        if len(out) == n:
            break
    return out


async def test_events_are_numbered_and_a_late_subscriber_replays_after_since() -> None:
    bus = EventBus(history=10)
    for i in range(5):
        bus.publish("ride.updated", {"id": str(i)})
    sub = bus.subscribe(since=3)
    got = await asyncio.wait_for(_take(sub, 2), 1.0)
    assert [e.seq for e in got] == [4, 5]
    assert got[0].envelope()["data"] == {"id": "3"}
    assert got[0].envelope()["type"] == "ride.updated"


async def test_telemetry_is_delivered_live_but_not_replayed() -> None:
    bus = EventBus()
    live = bus.subscribe()
    bus.publish("robot.telemetry", {"robot_id": "r1"})
    bus.publish("robot.updated", {"id": "r1"})
    assert [e.type for e in await _take(live, 2)] == ["robot.telemetry", "robot.updated"]
    replay = bus.subscribe(since=0)
    assert [e.type for e in await _take(replay, 1)] == ["robot.updated"]


async def test_a_subscriber_that_falls_behind_is_cut_off_not_waited_for() -> None:
    bus = EventBus(queue_size=3)
    slow = bus.subscribe()
    for i in range(10):
        bus.publish("ride.updated", {"i": i})
    got = [e async for e in slow]
    assert len(got) == 3 and slow.overflowed
    assert bus.subscriber_count == 0


async def test_a_type_filter_passes_only_the_wanted_types() -> None:
    bus = EventBus()
    rides = bus.subscribe(types=frozenset({"ride.updated"}))
    bus.publish("robot.updated", {})
    bus.publish("ride.updated", {"id": "1"})
    assert [e.type for e in await _take(rides, 1)] == ["ride.updated"]
