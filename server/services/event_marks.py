"""A database-backed ``server.link.seq_store.EventSeqStore``: exactly-once across restarts.

The hub applies an agent event only if its seq is above the stored mark, so a
dispatcher killed after applying an event but before acknowledging it does not
apply the event again when the agent replays it.
"""

from __future__ import annotations

from server.db.models import AgentEventMark, utcnow
from server.db.session import Database


class DbEventSeqStore:
    def __init__(self, db: Database) -> None:
        self.db = db

    async def last_applied(self, robot_id: str, agent_session: str) -> int:
        async with self.db.read() as session:
            mark = await session.get(AgentEventMark, robot_id)
        return mark.seq if mark is not None and mark.agent_session == agent_session else 0

    async def mark_applied(self, robot_id: str, agent_session: str, seq: int) -> None:
        async with self.db.write() as session:
            mark = await session.get(AgentEventMark, robot_id)
            if mark is None:
                session.add(AgentEventMark(robot_id=robot_id, agent_session=agent_session, seq=seq))
                return
            if mark.agent_session != agent_session or seq > mark.seq:
                mark.agent_session = agent_session
                mark.seq = seq
                mark.updated_at = utcnow()
