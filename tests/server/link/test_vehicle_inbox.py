"""The MQTT bridge's per-vehicle inbox: snapshots merged, connection messages kept in order."""

from __future__ import annotations

import asyncio

from server.link.vehicle_inbox import VehicleInbox


def drain(inbox: VehicleInbox) -> list[tuple[str, bytes]]:
    async def take() -> list[tuple[str, bytes]]:
        return [await inbox.get() for _ in range(len(inbox))]

    return asyncio.run(take())


def test_a_backlog_of_states_leaves_only_the_newest_in_arrival_order() -> None:
    inbox = VehicleInbox()
    for i in range(50):
        inbox.put("state", b"s%d" % i)
        inbox.put("visualization", b"v%d" % i)
    inbox.put("state", b"s50")
    assert drain(inbox) == [("visualization", b"v49"), ("state", b"s50")]


def test_an_offline_waits_behind_one_state_at_most_and_is_never_merged() -> None:
    inbox = VehicleInbox()
    for i in range(20):
        inbox.put("state", b"s%d" % i)
    inbox.put("connection", b"OFFLINE")
    inbox.put("connection", b"ONLINE")
    inbox.put("state", b"after-1")
    inbox.put("state", b"after-2")  # merges with after-1, never with s19 before the connection
    inbox.put("factsheet", b"f")
    assert drain(inbox) == [
        ("state", b"s19"),
        ("connection", b"OFFLINE"),
        ("connection", b"ONLINE"),
        ("state", b"after-2"),
        ("factsheet", b"f"),
    ]


async def test_a_reader_waits_for_the_next_message() -> None:
    inbox = VehicleInbox()
    reader = asyncio.create_task(inbox.get())
    await asyncio.sleep(0)
    assert not reader.done()
    inbox.put("connection", b"ONLINE")
    assert await asyncio.wait_for(reader, 1.0) == ("connection", b"ONLINE")
    assert len(inbox) == 0
