"""Group commit of ride requests: the requests that arrive together share one transaction.

An Idempotency-Key belongs to its caller: a retry is a request with the same key
from the same token (``created_by``), and another caller's key is a new ride.

At most one batch is being written at a time; requests arriving meanwhile wait
for the next one. At low load a batch holds one request and adds no delay; under
load the per-transaction cost (BEGIN, COMMIT, a thread hop per statement on
SQLite) is paid once per batch instead of once per ride. A request that cannot
be written does not fail its neighbours: a failed batch is retried one by one.
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass, field
from typing import Any, cast

from sqlalchemy import Row, Table, insert, select
from sqlalchemy.engine import Connection
from sqlalchemy.exc import IntegrityError

from protocol.states import RideStatus
from server.db.models import AuditEntry, Ride, utcnow
from server.db.session import Database
from server.domain.errors import IdempotencyKeyReused
from server.schemas import RideCreate, RidePublic
from server.services.event_bus import EventBus
from server.services.views import ride_public

log = logging.getLogger("towfleet.dispatcher")
PRIORITY_RANK = {"urgent": 0, "normal": 1}
MAX_BATCH = 128  # rides per transaction
RIDES = cast(Table, Ride.__table__)
AUDIT = cast(Table, AuditEntry.__table__)


@dataclass(frozen=True, slots=True)
class Created:
    ride: RidePublic
    replayed: bool


@dataclass(eq=False)
class PendingRide:
    body: RideCreate
    actor: str  # the caller (``token:<id>``), stored as ``created_by``: a key's scope
    towing_m: float
    key: str | None
    fingerprint: str | None  # of the body, when ``key`` is given
    future: asyncio.Future[Created] = field(
        default_factory=lambda: asyncio.get_running_loop().create_future()
    )

    @property
    def scoped_key(self) -> tuple[str, str] | None:
        """(caller, Idempotency-Key): a key names a request of its caller only."""
        return None if self.key is None else (self.actor, self.key)


def _row(item: PendingRide) -> dict[str, Any]:
    """The ``rides`` row of a new request (inserted with SQLAlchemy Core, in bulk)."""
    now = utcnow()
    body = item.body
    return {
        "status": RideStatus.QUEUED.value,
        "priority": body.priority,
        "priority_rank": PRIORITY_RANK[body.priority],
        "pickup": body.pickup,
        "destination": body.destination,
        "wheelchair_model": body.wheelchair_model,
        "patient_ref": body.patient_ref,
        "towing_distance_m": item.towing_m,
        "idempotency_key": item.key,
        "request_hash": item.fingerprint,
        "created_by": item.actor,
        "created_at": now,
        "updated_at": now,
    }


def _public(ride_id: int, row: dict[str, Any]) -> RidePublic:
    return RidePublic(
        id=str(ride_id),
        status=RideStatus.QUEUED,
        pickup=row["pickup"],
        destination=row["destination"],
        priority=row["priority"],
        wheelchair_model=row["wheelchair_model"],
        patient_ref=row["patient_ref"],
        robot_id=None,
        failure_reason=None,
        created_at=row["created_at"],
        updated_at=row["updated_at"],
    )


def _replay(ride: Ride | Row[Any], item: PendingRide) -> Created:
    """The earlier ride of this key, or ``IdempotencyKeyReused`` if the body differs."""
    if ride.request_hash != item.fingerprint:
        raise IdempotencyKeyReused(item.key or "", ride.id)
    return Created(ride_public(ride), replayed=True)  # type: ignore[arg-type]  # a Row reads alike


class RideIntake:
    def __init__(self, db: Database, bus: EventBus, *, max_batch: int = MAX_BATCH) -> None:
        self.db = db
        self.bus = bus
        self.max_batch = max_batch
        self._pending: list[PendingRide] = []
        self._writer: asyncio.Task[None] | None = None

    async def submit(self, item: PendingRide) -> Created:
        self._pending.append(item)
        if self._writer is None or self._writer.done():
            self._writer = asyncio.create_task(self._drain())
        # shield: a client that hangs up does not cancel a write its neighbours share
        return await asyncio.shield(item.future)

    async def _drain(self) -> None:
        while self._pending:
            batch = self._pending[: self.max_batch]
            del self._pending[: self.max_batch]
            try:
                await self._write_batch(batch)
            except BaseException as exc:  # never leave a request waiting forever
                for item in batch:
                    if not item.future.done():
                        item.future.set_exception(exc)
                if not isinstance(exc, Exception):
                    raise

    async def _write_batch(self, batch: list[PendingRide]) -> None:
        try:
            outcomes = await self._write(batch)
        except Exception as exc:
            if len(batch) > 1:
                log.warning("a batch of %d rides failed (%s); writing one by one", len(batch), exc)
                for item in batch:
                    await self._write_batch([item])
                return
            batch[0].future.set_exception(await self._after_failure(batch[0], exc))
            return
        for item, outcome in zip(batch, outcomes, strict=True):
            if isinstance(outcome, Exception):
                item.future.set_exception(outcome)
            else:
                item.future.set_result(outcome)

    async def _after_failure(self, item: PendingRide, exc: Exception) -> Exception:
        """A key another process inserted first (PostgreSQL): answer with its ride."""
        if not isinstance(exc, IntegrityError) or item.key is None:
            return exc
        async with self.db.read() as session:
            query = select(Ride).where(
                Ride.created_by == item.actor, Ride.idempotency_key == item.key
            )
            ride = await session.scalar(query)
        if ride is None:
            return exc
        try:
            item.future.set_result(_replay(ride, item))
        except IdempotencyKeyReused as reused:
            return reused
        return exc

    async def _write(self, batch: list[PendingRide]) -> list[Created | Exception]:
        """One transaction (one hop to SQLite's thread), then the events of the new rides."""
        answers, publics = await self.db.run_write(lambda conn: _write_batch_sync(conn, batch))
        for public in publics:
            self.bus.publish("ride.updated", public.model_dump(mode="json"))
        return answers


def _write_batch_sync(
    conn: Connection, batch: list[PendingRide]
) -> tuple[list[Created | Exception], list[RidePublic]]:
    """A bulk INSERT of the new rides and one of their audit rows; the answer to each request.

    Core inserts rather than ORM objects: the unit of work's bookkeeping per object
    cost more than the database itself.
    """
    earlier = _earlier(conn, batch)
    rows: list[dict[str, Any]] = []
    slots: list[int | Created | Exception] = []  # row index, or the answer itself
    by_key: dict[tuple[str, str], int] = {}
    for item in batch:
        key = item.scoped_key
        if key is not None and key in earlier:
            slots.append(_replay_or_error(earlier[key], item))
        elif key is not None and key in by_key:
            slots.append(-1 - by_key[key])  # a repeat inside this batch
        else:
            if key is not None:
                by_key[key] = len(rows)
            slots.append(len(rows))
            rows.append(_row(item))
    ids = _insert(conn, rows)
    publics = [_public(i, row) for i, row in zip(ids, rows, strict=True)]
    _audit(conn, rows, ids)
    answers = [
        _answer(slot, item, rows, ids, publics) for slot, item in zip(slots, batch, strict=True)
    ]
    return answers, publics


def _insert(conn: Connection, rows: list[dict[str, Any]]) -> list[int]:
    if not rows:
        return []
    statement = insert(RIDES).returning(RIDES.c.id, sort_by_parameter_order=True)
    return list(conn.execute(statement, rows).scalars().all())


def _answer(
    slot: int | Created | Exception,
    item: PendingRide,
    rows: list[dict[str, Any]],
    ids: list[int],
    publics: list[RidePublic],
) -> Created | Exception:
    if not isinstance(slot, int):
        return slot
    if slot >= 0:
        return Created(publics[slot], replayed=False)
    first = -1 - slot
    if rows[first]["request_hash"] != item.fingerprint:
        return IdempotencyKeyReused(item.key or "", ids[first])
    return Created(publics[first], replayed=True)


def _earlier(conn: Connection, batch: list[PendingRide]) -> dict[tuple[str, str], Row[Any]]:
    """The stored rides of the batch's (caller, key) pairs."""
    wanted = {key for item in batch if (key := item.scoped_key) is not None}
    if not wanted:
        return {}
    query = select(RIDES).where(
        RIDES.c.idempotency_key.in_({key for _, key in wanted}),
        RIDES.c.created_by.in_({caller for caller, _ in wanted}),
    )
    return {
        pair: row
        for row in conn.execute(query)
        if (pair := (row.created_by, row.idempotency_key)) in wanted
    }


def _audit(conn: Connection, rows: list[dict[str, Any]], ids: list[int]) -> None:
    """The audit rows commit with the rides (the events leave after the commit)."""
    audit = [
        {
            "entity": "ride",
            "entity_id": str(ride_id),
            "from_status": None,
            "to_status": RideStatus.QUEUED.value,
            "actor": row["created_by"],
            "reason": f"{row['priority']} ride requested",
            "at": row["created_at"],
        }
        for row, ride_id in zip(rows, ids, strict=True)
    ]
    if audit:
        conn.execute(insert(AUDIT), audit)


def _replay_or_error(ride: Row[Any], item: PendingRide) -> Created | Exception:
    try:
        return _replay(ride, item)
    except IdempotencyKeyReused as exc:
        return exc
