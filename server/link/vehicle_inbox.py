"""One vehicle's inbox on the MQTT bridge: its messages in arrival order, snapshots merged.

A VDA 5050 ``state`` holds everything an older one did (docs/vda5050.md: missed
states lose nothing), and a ``visualization`` or ``factsheet`` replaces the last one
as well. A dispatcher slower than the vehicle for a while (a loaded machine, a slow
database write) would otherwise work through a growing backlog of stale states, and
a ``connection`` message queued behind them (``OFFLINE``, the last will) would wait
for all of them before the robot is marked disconnected.

So a snapshot replaces the one of its topic still waiting since the last queued
``connection`` message and takes its place at the back. ``connection`` messages are
never merged or dropped (QoS 1, each a change the dispatcher must see), and a
snapshot sent after one is never merged with one sent before it.
"""

from __future__ import annotations

import asyncio
from collections import deque

SNAPSHOTS: frozenset[str] = frozenset({"state", "visualization", "factsheet"})


class VehicleInbox:
    """What one vehicle sent and the bridge has not handled yet; one reader."""

    def __init__(self) -> None:
        self._items: deque[tuple[str, bytes]] = deque()
        self._arrived = asyncio.Event()

    def __len__(self) -> int:
        return len(self._items)

    def put(self, name: str, data: bytes) -> None:
        if name in SNAPSHOTS:
            for i in range(len(self._items) - 1, -1, -1):
                queued = self._items[i][0]
                if queued == "connection":
                    break
                if queued == name:
                    del self._items[i]
                    break
        self._items.append((name, data))
        self._arrived.set()

    async def get(self) -> tuple[str, bytes]:
        while not self._items:
            self._arrived.clear()
            await self._arrived.wait()
        return self._items.popleft()
