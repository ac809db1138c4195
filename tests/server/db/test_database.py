"""Database URLs, the SQLite pragmas, migrations, and the one-active-ride-per-robot index."""

from __future__ import annotations

import pytest
from server_kit import DatabaseTarget
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError

from server.db.models import Ride, Robot, utcnow
from server.db.session import DatabaseUrlError, normalize_database_url


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ("sqlite:///data/towfleet.db", "sqlite+aiosqlite:///data/towfleet.db"),
        ("sqlite:////var/lib/towfleet/t.db", "sqlite+aiosqlite:////var/lib/towfleet/t.db"),
        (
            "postgresql://postgres@127.0.0.1:5432/test",
            "postgresql+asyncpg://postgres@127.0.0.1:5432/test",
        ),
        ("postgres://u:pw@db:5432/fleet", "postgresql+asyncpg://u:pw@db:5432/fleet"),
        ("postgresql+asyncpg://u@h/db", "postgresql+asyncpg://u@h/db"),
    ],
)
def test_plain_urls_get_their_async_driver(given: str, expected: str) -> None:
    assert normalize_database_url(given) == expected


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ("mysql://u@h/db", "scheme 'mysql' is not supported"),
        ("postgresql+psycopg2://u@h/db", "driver 'psycopg2' is not async"),
        ("sqlite://", "needs a file path"),
        ("not a url", "is not a URL"),
    ],
)
def test_unusable_urls_are_refused_with_the_reason(given: str, message: str) -> None:
    with pytest.raises(DatabaseUrlError, match=message):
        normalize_database_url(given)


async def test_migrations_build_every_table_and_running_them_twice_is_harmless(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await db.migrate()
        await db.migrate()
        async with db.engine.connect() as conn:
            tables = await conn.run_sync(lambda c: set(inspect(c).get_table_names()))
            version = (await conn.execute(text("SELECT version_num FROM alembic_version"))).scalar()
        assert {
            "robots",
            "rides",
            "audit_log",
            "api_tokens",
            "agent_event_marks",
            "users",
            "user_sessions",
            "sign_in_failures",
        } <= tables
        assert version == "0006"
    finally:
        await db.dispose()


async def test_sqlite_runs_in_wal_mode(tmp_path) -> None:  # type: ignore[no-untyped-def]
    db = DatabaseTarget(f"sqlite:///{tmp_path / 'x.db'}").database()
    try:
        await db.migrate()
        async with db.read() as session:
            assert (await session.execute(text("PRAGMA journal_mode"))).scalar() == "wal"
            assert (await session.execute(text("PRAGMA foreign_keys"))).scalar() == 1
    finally:
        await db.dispose()


def _ride(robot_id: str | None, status: str) -> Ride:
    now = utcnow()
    return Ride(
        status=status,
        priority="normal",
        priority_rank=1,
        pickup="A",
        destination="B",
        robot_id=robot_id,
        created_by="test",
        created_at=now,
        updated_at=now,
    )


async def test_the_database_itself_refuses_a_second_active_ride_for_a_robot(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await db.migrate()
        async with db.write() as session:
            now = utcnow()
            session.add(Robot(id="r1", name="r1", status="busy", created_at=now, updated_at=now))
            await session.flush()
            session.add_all(
                [_ride("r1", "towing"), _ride("r1", "completed"), _ride("r1", "failed")]
            )
        with pytest.raises(IntegrityError, match=r"(?i)unique"):
            async with db.write() as session:
                session.add(_ride("r1", "assigned"))
        async with db.read() as session:
            count = (await session.execute(text("SELECT count(*) FROM rides"))).scalar()
        assert count == 3
    finally:
        await db.dispose()
