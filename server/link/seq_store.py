"""Which agent events were applied: the basis of exactly-once delivery to the listener.

Each agent numbers its events 1, 2, 3 ... within an *agent session* (a random id
chosen at agent start). The hub applies an event only if its seq is above the
stored high-water mark, then raises the mark and acknowledges. The in-memory
store survives reconnects; a store backed by the database also survives a
dispatcher restart (pass one to ``LinkHub(seq_store=...)``).
"""

from __future__ import annotations

from typing import Protocol


class EventSeqStore(Protocol):
    async def last_applied(self, robot_id: str, agent_session: str) -> int:
        """Highest seq applied for this robot and session (0 if none or a new session)."""

    async def mark_applied(self, robot_id: str, agent_session: str, seq: int) -> None:
        """Record ``seq`` as applied; a new session replaces the robot's old one."""


class MemoryEventSeqStore:
    """One (session, high-water mark) per robot, in this process only."""

    def __init__(self) -> None:
        self._marks: dict[str, tuple[str, int]] = {}

    async def last_applied(self, robot_id: str, agent_session: str) -> int:
        session, seq = self._marks.get(robot_id, ("", 0))
        return seq if session == agent_session else 0

    async def mark_applied(self, robot_id: str, agent_session: str, seq: int) -> None:
        self._marks[robot_id] = (agent_session, seq)
