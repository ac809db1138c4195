"""The clock the agent link's rules run on: the event loop's, or a test's.

Heartbeats, the silence and hello timeouts, the state rate and the reconnect
backoff are rules about time. Both ends of the link (``server.link.LinkHub``,
``robot_agent.link_client.AgentLinkClient``) take a ``LinkClock`` so that a test
can drive them with a clock it moves by hand and assert a rule exactly, instead
of sleeping against a loaded machine. Production uses ``LOOP_CLOCK``: asyncio's
own ``sleep`` and ``wait_for``, so its behaviour is that of the plain calls.

Guards on real I/O (the WebSocket handshake, a send to a peer that stopped
reading) stay on the event loop's clock: they bound the network, not the protocol.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import Protocol, TypeVar

T = TypeVar("T")


class LinkClock(Protocol):
    async def sleep(self, seconds: float) -> None:
        """Return after ``seconds`` of this clock."""

    async def wait_for(self, aw: Awaitable[T], timeout_s: float) -> T:
        """``aw``'s result, or ``TimeoutError`` (``aw`` cancelled) after ``timeout_s``."""


class LoopClock:
    """The running event loop's monotonic clock (``asyncio.sleep``, ``asyncio.wait_for``)."""

    async def sleep(self, seconds: float) -> None:
        await asyncio.sleep(seconds)

    async def wait_for(self, aw: Awaitable[T], timeout_s: float) -> T:
        return await asyncio.wait_for(aw, timeout_s)


LOOP_CLOCK = LoopClock()
