"""A database-backed ``server.link.seq_store.EventSeqStore``: exactly-once across restarts.

The hub applies an agent event only if its seq is above the stored mark. The
listener writes the mark in the same transaction as the event's effects
(``record``), so a dispatcher killed at any moment either applied the event and
knows it, or did neither; the hub's own ``mark_applied`` afterwards is then a
no-op. Marks are cached in memory (this process is their only writer).
"""

from __future__ import annotations

from sqlalchemy.ext.asyncio import AsyncSession

from server.db.models import AgentEventMark, utcnow
from server.db.session import Database


class DbEventSeqStore:
    def __init__(self, db: Database) -> None:
        self.db = db
        self._marks: dict[str, tuple[str, int]] = {}

    async def last_applied(self, robot_id: str, agent_session: str) -> int:
        mark = self._marks.get(robot_id)
        if mark is None:
            async with self.db.read() as session:
                row = await session.get(AgentEventMark, robot_id)
            mark = (row.agent_session, row.seq) if row is not None else ("", 0)
            self._marks[robot_id] = mark
        return mark[1] if mark[0] == agent_session else 0

    async def mark_applied(self, robot_id: str, agent_session: str, seq: int) -> None:
        if self._marks.get(robot_id) == (agent_session, seq):
            return  # recorded with the event's own transaction
        async with self.db.write() as session:
            await self.record(session, robot_id, agent_session, seq)
        self.remember(robot_id, agent_session, seq)

    async def record(
        self, session: AsyncSession, robot_id: str, agent_session: str, seq: int
    ) -> None:
        """Write the mark inside the caller's transaction (call ``remember`` after commit)."""
        row = await session.get(AgentEventMark, robot_id)
        if row is None:
            session.add(
                AgentEventMark(
                    robot_id=robot_id, agent_session=agent_session, seq=seq, updated_at=utcnow()
                )
            )
        elif row.agent_session != agent_session or seq > row.seq:
            row.agent_session, row.seq, row.updated_at = agent_session, seq, utcnow()

    def remember(self, robot_id: str, agent_session: str, seq: int) -> None:
        self._marks[robot_id] = (agent_session, seq)
