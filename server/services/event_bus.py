"""In-process event bus behind ``WS /api/v1/events``.

Each event gets a sequence number; the last ``history`` events are kept so a
client that reconnects with ``since=SEQ`` misses nothing. A subscriber that falls
more than ``queue_size`` events behind is cut off (its stream ends with
``overflowed`` set) rather than slowing the dispatcher down; one whose token is
revoked is cut off with ``revoked`` set (``server.services.revocation``).

With replicas (``server.cluster``), ``relay`` hands each event published here to
the other replicas, and ``deliver`` takes theirs: a subscriber on any replica sees
the whole fleet. ``seq`` numbers are this replica's own.
"""

from __future__ import annotations

import asyncio
import json
from collections import deque
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any, Literal

EventType = Literal[
    "ride.updated",
    "robot.updated",
    "robot.telemetry",
    "traffic.updated",
    "traffic.deadlock",
    "traffic.blocked",
    "traffic.rerouted",
]


@dataclass(frozen=True, slots=True)
class Event:
    type: EventType
    seq: int
    at: datetime
    data: dict[str, Any]

    def envelope(self) -> dict[str, Any]:
        return {"type": self.type, "seq": self.seq, "at": self.at.isoformat(), "data": self.data}

    @property
    def text(self) -> str:
        return json.dumps(self.envelope(), separators=(",", ":"), default=str)


@dataclass(eq=False)
class Subscription:
    """One subscriber's queue; iterate it to receive events in ``seq`` order."""

    bus: EventBus
    types: frozenset[str] | None
    token_id: str | None = None  # of the token the subscriber authenticated with
    queue: asyncio.Queue[Event | None] = field(default_factory=asyncio.Queue)
    overflowed: bool = False
    revoked: bool = False
    last_seq: int = 0

    def offer(self, event: Event) -> None:
        if self.types is not None and event.type not in self.types:
            return
        if self.queue.qsize() >= self.bus.queue_size:
            self.overflowed = True
            self.bus.unsubscribe(self)
            self.queue.put_nowait(None)
            return
        self.queue.put_nowait(event)

    def close(self) -> None:
        self.bus.unsubscribe(self)
        self.queue.put_nowait(None)

    async def __aiter__(self) -> AsyncIterator[Event]:
        while (event := await self.queue.get()) is not None:
            self.last_seq = event.seq
            yield event


class EventBus:
    def __init__(self, *, history: int = 1000, queue_size: int = 512) -> None:
        self.queue_size = queue_size
        self._seq = 0
        self._history: deque[Event] = deque(maxlen=history)
        self._subscribers: set[Subscription] = set()
        self.relay: Callable[[EventType, dict[str, Any]], None] | None = None

    @property
    def subscriber_count(self) -> int:
        return len(self._subscribers)

    def publish(self, type_: EventType, data: dict[str, Any]) -> Event:
        """Number the event, keep it in the history, hand it to every subscriber."""
        if self.relay is not None:
            self.relay(type_, data)
        return self.deliver(type_, data)

    def deliver(self, type_: EventType, data: dict[str, Any]) -> Event:
        """``publish`` without the relay: an event another replica published."""
        self._seq += 1
        event = Event(type=type_, seq=self._seq, at=datetime.now(UTC), data=data)
        # Telemetry is high-rate and only the latest matters: keep it out of the replay.
        if type_ != "robot.telemetry":
            self._history.append(event)
        for sub in list(self._subscribers):
            sub.offer(event)
        return event

    def subscribe(
        self,
        *,
        since: int | None = None,
        types: frozenset[str] | None = None,
        token_id: str | None = None,
    ) -> Subscription:
        """A new subscription, first replaying kept events with ``seq > since``."""
        sub = Subscription(bus=self, types=types, token_id=token_id)
        if since is not None:
            for event in self._history:
                if event.seq > since:
                    sub.offer(event)
        self._subscribers.add(sub)
        return sub

    def token_ids(self) -> set[str]:
        """The tokens the current subscribers authenticated with."""
        return {sub.token_id for sub in self._subscribers if sub.token_id is not None}

    def revoke(self, token_ids: set[str]) -> int:
        """End the subscriptions of these tokens (``revoked`` set); how many ended."""
        ended = [sub for sub in self._subscribers if sub.token_id in token_ids]
        for sub in ended:
            sub.revoked = True
            sub.close()
        return len(ended)

    def unsubscribe(self, sub: Subscription) -> None:
        self._subscribers.discard(sub)

    def close_all(self) -> None:
        for sub in list(self._subscribers):
            sub.close()
