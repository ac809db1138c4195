"""Ride requests: create (idempotent), list, read, cancel."""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass

from sqlalchemy import select

from protocol.agent_link import InstantAction
from protocol.states import RideStatus
from server.db.models import Ride, Robot
from server.db.session import Database
from server.domain.errors import InvalidRequest, NotFound, RobotUnreachable
from server.schemas import RideCreate, RideDetail, RidePage, RidePublic
from server.security import Principal
from server.services.audit import history
from server.services.docking_help import check_waiting, record_retry
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan, check_wheelchair_model
from server.services.order_tracking import instant_action
from server.services.ride_intake import Created, PendingRide, RideIntake
from server.services.transitions import detach_ride, move_ride
from server.services.unit_of_work import Unit, unit_of_work
from server.services.views import ride_detail, ride_public

MAX_PAGE = 200
Send = Callable[[str, InstantAction], Awaitable[bool]]  # OrderSender.action: False if down
MAX_RIDE_ID = 2**31 - 1  # rides.id is a 32-bit INTEGER on PostgreSQL


@dataclass(frozen=True, slots=True)
class RideFilter:
    statuses: Sequence[RideStatus] = ()
    priority: str | None = None
    robot_id: str | None = None


def request_fingerprint(body: RideCreate) -> str:
    canonical = json.dumps(body.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def encode_cursor(ride_id: int) -> str:
    return base64.urlsafe_b64encode(f"ride:{ride_id}".encode()).decode().rstrip("=")


def decode_cursor(cursor: str) -> int:
    try:
        text = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)).decode()
        kind, _, value = text.partition(":")
        if kind != "ride" or not (value.isascii() and value.isdigit()):
            raise ValueError(kind)
        if int(value) > MAX_RIDE_ID:
            raise ValueError(value)
        return int(value)
    except (binascii.Error, UnicodeDecodeError, ValueError):
        raise InvalidRequest("cursor", "not a cursor returned by this API") from None


def parse_ride_id(text: str) -> int:
    """Ride ids are opaque strings to clients; ours are decimal integers."""
    if not (text.isascii() and text.isdigit()) or len(text) > 10 or int(text) > MAX_RIDE_ID:
        raise NotFound("ride", text)
    return int(text)


class RideService:
    def __init__(self, *, db: Database, bus: EventBus, floor: FloorPlan, fleet: Fleet) -> None:
        self.db = db
        self.bus = bus
        self.floor = floor
        self.fleet = fleet
        self.intake = RideIntake(db, bus)

    def validate(self, body: RideCreate) -> float:
        """Check stations, model and route; return the towing distance [m]."""
        self.floor.station(body.pickup, field="pickup")
        self.floor.station(body.destination, field="destination")
        check_wheelchair_model(body.wheelchair_model)
        return self.floor.route(body.pickup, body.destination, mode="towing").distance_m

    async def create(
        self, body: RideCreate, *, principal: Principal, idempotency_key: str | None
    ) -> Created:
        """Queue a ride. A retried request with the same key returns the first ride."""
        pending = PendingRide(
            body=body,
            actor=principal.actor,
            towing_m=self.validate(body),
            key=idempotency_key,
            # Only a keyed request can be replayed; the hash is what a retry is checked against.
            fingerprint=request_fingerprint(body) if idempotency_key is not None else None,
        )
        return await self.intake.submit(pending)

    async def list(self, where: RideFilter, *, limit: int, cursor: str | None) -> RidePage:
        """Newest first; ``next_cursor`` continues after the last item."""
        query = select(Ride).order_by(Ride.id.desc()).limit(limit + 1)
        if where.statuses:
            query = query.where(Ride.status.in_([s.value for s in where.statuses]))
        if where.priority is not None:
            query = query.where(Ride.priority == where.priority)
        if where.robot_id is not None:
            query = query.where(Ride.robot_id == where.robot_id)
        if cursor is not None:
            query = query.where(Ride.id < decode_cursor(cursor))
        async with self.db.read() as session:
            rows = list((await session.scalars(query)).all())
        more = len(rows) > limit
        rows = rows[:limit]
        return RidePage(
            items=[ride_public(r, docking_blocked=self._blocked(r)) for r in rows],
            next_cursor=encode_cursor(rows[-1].id) if more and rows else None,
        )

    async def read(self, ride_id: int) -> RideDetail | None:
        async with self.db.read() as session:
            ride = await session.get(Ride, ride_id)
            if ride is None:
                return None
            events = await history(session, "ride", ride.id)
            return ride_detail(ride, events, docking_blocked=self._blocked(ride))

    def _blocked(self, ride: Ride) -> str | None:
        live = self.fleet.live.get(ride.robot_id) if ride.robot_id else None
        return live.docking_blocked if live is not None else None

    async def retry_docking(self, ride_id: int, *, actor: str, send: Send) -> RidePublic:
        """Send ``retry_docking`` for a ride whose docking waits for staff, then record
        it (``server.services.docking_help``); ``Conflict`` if nothing waits."""
        async with unit_of_work(self.db, self.bus) as unit:
            ride = await self.lock_ride(unit, ride_id)
            robot_id = check_waiting(ride, self.fleet)
            reason = f"staff retried docking of ride {ride.id} at {ride.pickup}"
            action = instant_action("retry_docking", order_id=ride.order_id, reason=reason)
            if not await send(robot_id, action):
                raise RobotUnreachable(robot_id)
            record_retry(unit, self.fleet, ride, robot_id, actor=actor)
        return ride_public(ride)

    async def cancel(
        self, ride_id: int, *, actor: str
    ) -> tuple[RidePublic, str | None, str | None]:
        """Cancel a ride not yet towing; returns it and the robot and order to stop."""
        async with unit_of_work(self.db, self.bus) as unit:
            ride = await self.lock_ride(unit, ride_id)
            robot_id = ride.robot_id if RideStatus(ride.status).holds_robot else None
            order_id = ride.order_id
            move_ride(unit, ride, RideStatus.CANCELLED, actor=actor, reason="cancelled by staff")
            if robot_id is not None:
                robot = await unit.session.get(Robot, robot_id, with_for_update=unit.locks_rows)
                if robot is not None and robot.ride_id == ride.id:
                    detach_ride(
                        unit, self.fleet, robot, actor=actor, reason=f"ride {ride.id} cancelled"
                    )
        return ride_public(ride), robot_id, order_id

    async def lock_ride(self, unit: Unit, ride_id: int) -> Ride:
        ride = await unit.session.get(Ride, ride_id, with_for_update=unit.locks_rows)
        if ride is None:
            raise NotFound("ride", ride_id)
        return ride
