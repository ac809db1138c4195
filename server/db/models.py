"""Database tables. API schemas live in ``server.schemas``, never here.

Invariants enforced by the database itself, on SQLite and PostgreSQL alike: a robot
holds at most one active ride (partial unique index ``uq_rides_one_active_robot``
over the statuses in ``protocol.states.ACTIVE_RIDE_STATUSES``), and a caller uses an
Idempotency-Key for one ride (``uq_rides_idempotency`` on ``created_by``, the
caller's ``token:<id>``, and the key).
"""

from __future__ import annotations

from datetime import UTC, datetime

from sqlalchemy import (
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    SmallInteger,
    String,
    Text,
    TypeDecorator,
    text,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from protocol.states import ACTIVE_RIDE_STATUSES


def utcnow() -> datetime:
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator[datetime]):
    """A timezone-aware UTC timestamp; SQLite stores it naive, we read it back aware."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given; use datetime.now(UTC)")
        return (
            value.astimezone(UTC)
            if dialect.name == "postgresql"
            else value.astimezone(UTC).replace(tzinfo=None)
        )

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    pass


# Literal SQL for the partial index; the same text works on SQLite and PostgreSQL.
ACTIVE_STATUS_SQL = "status IN ({})".format(", ".join(f"'{s.value}'" for s in ACTIVE_RIDE_STATUSES))


class Robot(Base):
    __tablename__ = "robots"

    id: Mapped[str] = mapped_column(String(64), primary_key=True)
    name: Mapped[str] = mapped_column(String(128))
    status: Mapped[str] = mapped_column(String(16), default="offline")
    status_reason: Mapped[str | None] = mapped_column(String(500))
    # Copy of the one active ride's id (the rides index guarantees there is at most one).
    ride_id: Mapped[int | None] = mapped_column(Integer)
    charger: Mapped[str | None] = mapped_column(String(64))
    battery_soc: Mapped[float | None] = mapped_column(Float)
    pose_x_m: Mapped[float | None] = mapped_column(Float)
    pose_y_m: Mapped[float | None] = mapped_column(Float)
    pose_yaw_rad: Mapped[float | None] = mapped_column(Float)
    mode: Mapped[str | None] = mapped_column(String(32))
    speed_mps: Mapped[float | None] = mapped_column(Float)
    cross_track_m: Mapped[float | None] = mapped_column(Float)
    last_seen_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)


class Ride(Base):
    __tablename__ = "rides"
    __table_args__ = (
        Index("ix_rides_queue", "status", "priority_rank", "id"),
        Index(
            "uq_rides_one_active_robot",
            "robot_id",
            unique=True,
            sqlite_where=text(ACTIVE_STATUS_SQL),
            postgresql_where=text(ACTIVE_STATUS_SQL),
        ),
        Index("uq_rides_idempotency", "created_by", "idempotency_key", unique=True),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    status: Mapped[str] = mapped_column(String(16), default="queued")
    priority: Mapped[str] = mapped_column(String(8))
    priority_rank: Mapped[int] = mapped_column(SmallInteger)
    pickup: Mapped[str] = mapped_column(String(64))
    destination: Mapped[str] = mapped_column(String(64))
    wheelchair_model: Mapped[str | None] = mapped_column(String(64))
    patient_ref: Mapped[str | None] = mapped_column(String(64))
    robot_id: Mapped[str | None] = mapped_column(ForeignKey("robots.id"), index=True)
    failure_reason: Mapped[str | None] = mapped_column(String(500))
    order_id: Mapped[str | None] = mapped_column(String(64))
    # OrderMarks of the current order (server.services.order_tracking): dock and undock nodes.
    dock_node_index: Mapped[int | None] = mapped_column(Integer)
    dock_node_id: Mapped[str | None] = mapped_column(String(64))
    undock_node_index: Mapped[int | None] = mapped_column(Integer)
    undock_node_id: Mapped[str | None] = mapped_column(String(64))
    towing_distance_m: Mapped[float | None] = mapped_column(Float)
    idempotency_key: Mapped[str | None] = mapped_column(String(128))  # unique per created_by
    request_hash: Mapped[str | None] = mapped_column(String(64))
    created_by: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)


class AuditEntry(Base):
    """One row per state transition of a ride or a robot: who, when, from, to, why."""

    __tablename__ = "audit_log"
    __table_args__ = (Index("ix_audit_entity", "entity", "entity_id", "id"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    entity: Mapped[str] = mapped_column(String(8))
    entity_id: Mapped[str] = mapped_column(String(64))
    from_status: Mapped[str | None] = mapped_column(String(16))
    to_status: Mapped[str] = mapped_column(String(16))
    actor: Mapped[str] = mapped_column(String(80))
    reason: Mapped[str | None] = mapped_column(String(500))
    at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class ApiToken(Base):
    """A bearer token; only its SHA-256 is stored, the token itself is shown once."""

    __tablename__ = "api_tokens"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    role: Mapped[str] = mapped_column(String(8))
    robot_id: Mapped[str | None] = mapped_column(String(64))
    label: Mapped[str | None] = mapped_column(String(128))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class User(Base):
    """A person who signs in: by password (Argon2 hash only) or through OpenID Connect.

    Failed sign-ins are counted per name in ``sign_in_failures``, not here, so a
    name without an account is counted and locked the same way.
    """

    __tablename__ = "users"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    role: Mapped[str] = mapped_column(String(8))
    password_hash: Mapped[str | None] = mapped_column(String(256))
    # "<issuer> <sub>" of an OpenID Connect account; None for password accounts
    oidc_subject: Mapped[str | None] = mapped_column(String(512), unique=True)
    disabled_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    last_login_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class SignInFailure(Base):
    """Failed password sign-ins in a row for one sign-in name, whether an account has
    that name or not (``server.accounts``): ``locked_until`` is set at the limit; the
    count is forgotten ``lockout_s`` after the last failure. A success deletes the row.
    """

    __tablename__ = "sign_in_failures"

    username: Mapped[str] = mapped_column(String(64), primary_key=True)
    failed_logins: Mapped[int] = mapped_column(Integer, default=0)
    last_failed_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, index=True)
    locked_until: Mapped[datetime | None] = mapped_column(UTCDateTime)


class UserSession(Base):
    """A signed-in person's bearer; only its SHA-256 is stored, like a token's."""

    __tablename__ = "user_sessions"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    method: Mapped[str] = mapped_column(String(8))  # password or oidc
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime, index=True)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime)


class AgentEventMark(Base):
    """Highest agent event seq applied per robot and agent session (exactly-once events)."""

    __tablename__ = "agent_event_marks"

    robot_id: Mapped[str] = mapped_column(String(64), primary_key=True)
    agent_session: Mapped[str] = mapped_column(String(64))
    seq: Mapped[int] = mapped_column(Integer)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)


class TrafficPlan(Base):
    """A robot's order as the traffic manager sees it: what is released (its base).

    ``order_json`` is the whole order as sent (base and horizon); the robot may drive
    edges ``0 .. released_edges - 1``. Restored when the dispatcher starts, so no
    robot is granted what another still holds (``server.services.traffic``).
    """

    __tablename__ = "traffic_plans"

    robot_id: Mapped[str] = mapped_column(String(64), primary_key=True)
    order_id: Mapped[str] = mapped_column(String(64))
    order_update_id: Mapped[int] = mapped_column(Integer)
    released_edges: Mapped[int] = mapped_column(Integer)
    urgent: Mapped[int] = mapped_column(Integer, default=0)
    order_json: Mapped[str] = mapped_column(Text)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)


class TrafficHold(Base):
    """One reservation: ``robot_id`` holds traffic resource ``resource`` (routing.traffic)."""

    __tablename__ = "traffic_holds"

    robot_id: Mapped[str] = mapped_column(String(64), primary_key=True)
    resource: Mapped[str] = mapped_column(String(200), primary_key=True)
    direction: Mapped[int] = mapped_column(SmallInteger)  # +1 / -1 in its corridor; 0 standing
    since: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class ReplicaRow(Base):
    """One ``towfleet serve`` process on a shared PostgreSQL database (server.cluster).

    ``id`` is also the second key of the advisory lock the replica holds while it
    lives, so ``pg_locks`` tells which replicas are alive without any clock.
    """

    __tablename__ = "replicas"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(80))
    started_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class AgentLinkRow(Base):
    """Which replica holds a robot's link now (valid while that replica's lock is held)."""

    __tablename__ = "agent_links"

    robot_id: Mapped[str] = mapped_column(String(64), primary_key=True)
    replica: Mapped[int] = mapped_column(Integer)
    transport: Mapped[str] = mapped_column(String(16))
    since: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class LinkOutboxRow(Base):
    """An order or instant action for a robot linked to another replica; deleted once sent."""

    __tablename__ = "link_outbox"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    replica: Mapped[int] = mapped_column(Integer, index=True)
    robot_id: Mapped[str] = mapped_column(String(64))
    kind: Mapped[str] = mapped_column(String(16))  # order or action
    body: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class FleetEventRow(Base):
    """An event-stream event on its way to the other replicas' subscribers (kept briefly)."""

    __tablename__ = "fleet_events"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    replica: Mapped[int] = mapped_column(Integer)
    type: Mapped[str] = mapped_column(String(32))
    data: Mapped[str] = mapped_column(Text)
    at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, index=True)


class VdaOrderRow(Base):
    """The last order the VDA 5050 bridge sent each vehicle (server.services.vda_orders)."""

    __tablename__ = "vda_orders"

    robot_id: Mapped[str] = mapped_column(String(64), primary_key=True)
    order_id: Mapped[str] = mapped_column(String(64))
    order_json: Mapped[str] = mapped_column(Text)
    sent_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow, onupdate=utcnow)
