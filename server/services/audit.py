"""The audit log: every ride and robot transition with its actor, time and reason."""

from __future__ import annotations

from enum import StrEnum

from sqlalchemy import select
from sqlalchemy.ext.asyncio import AsyncSession

from server.db.models import AuditEntry, utcnow

DISPATCHER_ACTOR = "dispatcher"


def record_transition(
    session: AsyncSession,
    *,
    entity: str,
    entity_id: object,
    from_status: StrEnum | str | None,
    to_status: StrEnum | str,
    actor: str,
    reason: str | None = None,
) -> AuditEntry:
    """Add one audit row to the session's transaction (committed with the change)."""
    entry = AuditEntry(
        entity=entity,
        entity_id=str(entity_id),
        from_status=None if from_status is None else str(from_status),
        to_status=str(to_status),
        actor=actor,
        reason=None if reason is None else reason[:500],
        at=utcnow(),
    )
    session.add(entry)
    return entry


async def history(session: AsyncSession, entity: str, entity_id: object) -> list[AuditEntry]:
    """The transitions of one ride or robot, oldest first."""
    query = (
        select(AuditEntry)
        .where(AuditEntry.entity == entity, AuditEntry.entity_id == str(entity_id))
        .order_by(AuditEntry.id)
    )
    return list((await session.scalars(query)).all())
