"""Each migration on a database that holds rows: what it changes, and that it keeps them."""

from __future__ import annotations

from datetime import datetime
from typing import Any

import pytest
from alembic import command
from alembic.config import Config
from server_kit import DatabaseTarget
from sqlalchemy import inspect, text
from sqlalchemy.engine import Connection
from sqlalchemy.exc import IntegrityError

from server.db.session import MIGRATIONS_INI, Database

RIDE = (
    "INSERT INTO rides (status, priority, priority_rank, pickup, destination, robot_id,"
    " idempotency_key, request_hash, created_by, created_at, updated_at) VALUES"
    " (:status, 'normal', 1, 'Lobby', 'Ward A', :robot, :key, :hash, :by, :at, :at)"
)
AT = datetime(2025, 3, 1, 9, 12, 3)  # the rows are never read back as times


async def upgrade(db: Database, revision: str, *, down: bool = False) -> None:
    """``alembic upgrade REVISION`` (``downgrade`` with ``down``), as ``Database.migrate``
    runs it for head."""

    def run(connection: Connection) -> None:
        config = Config(str(MIGRATIONS_INI))
        config.set_main_option("script_location", str(MIGRATIONS_INI.parent / "migrations"))
        config.attributes["connection"] = connection
        (command.downgrade if down else command.upgrade)(config, revision)

    async with db.engine.begin() as conn:
        if db.schema:
            await conn.execute(text(f'CREATE SCHEMA IF NOT EXISTS "{db.schema}"'))
        await conn.run_sync(run)


async def add_ride(db: Database, **values: Any) -> None:
    row = {"status": "queued", "robot": None, "key": None, "hash": None, "at": AT, **values}
    async with db.engine.begin() as conn:
        await conn.execute(text(RIDE), row)


async def test_0002_makes_idempotency_keys_per_caller_and_keeps_every_ride(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await upgrade(db, "0001")
        async with db.engine.begin() as conn:
            await conn.execute(
                text(
                    "INSERT INTO robots (id, name, status, created_at, updated_at)"
                    " VALUES ('r1', 'r1', 'busy', :at, :at)"
                ),
                {"at": AT},
            )
        await add_ride(db, key="bed-4", hash="h1", by="token:staff1")
        await add_ride(db, status="towing", robot="r1", by="token:staff1")
        await upgrade(db, "0002")
        async with db.engine.connect() as conn:
            version = (await conn.execute(text("SELECT version_num FROM alembic_version"))).scalar()
            rows = (
                await conn.execute(
                    text("SELECT id, status, idempotency_key, created_by FROM rides ORDER BY id")
                )
            ).all()
        assert version == "0002"
        assert [tuple(r) for r in rows] == [
            (1, "queued", "bed-4", "token:staff1"),
            (2, "towing", None, "token:staff1"),
        ]
        await add_ride(db, key="bed-4", hash="h1", by="token:admin1")  # another caller's key
        with pytest.raises(IntegrityError, match=r"(?i)unique"):
            await add_ride(db, key="bed-4", hash="h2", by="token:staff1")  # the same caller's
        with pytest.raises(IntegrityError, match=r"(?i)unique"):
            await add_ride(db, status="assigned", robot="r1", by="token:staff1")  # still one
        await add_ride(db, by="token:staff1")  # rides without a key never collide
    finally:
        await db.dispose()


async def test_0003_adds_people_and_sessions_and_keeps_rides_and_tokens(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await upgrade(db, "0002")
        async with db.engine.begin() as conn:
            await conn.execute(
                text(
                    "INSERT INTO api_tokens (id, token_hash, role, created_at)"
                    " VALUES ('abc123def456', :hash, 'staff', :at)"
                ),
                {"hash": "0" * 64, "at": AT},
            )
        await add_ride(db, key="bed-4", hash="h1", by="token:abc123def456")
        await upgrade(db, "0004")
        async with db.engine.begin() as conn:
            version = (await conn.execute(text("SELECT version_num FROM alembic_version"))).scalar()
            kept = (await conn.execute(text("SELECT idempotency_key, created_by FROM rides"))).all()
            tokens = (await conn.execute(text("SELECT id, role FROM api_tokens"))).all()
            await conn.execute(
                text(
                    "INSERT INTO users (username, role, password_hash, created_at)"
                    " VALUES ('alice', 'staff', '$argon2id$x', :at)"
                ),
                {"at": AT},
            )
            user = (await conn.execute(text("SELECT id, failed_logins FROM users"))).one()
            await conn.execute(
                text(
                    "INSERT INTO user_sessions (id, token_hash, user_id, method, created_at,"
                    " expires_at) VALUES ('s1', :hash, :user, 'password', :at, :at)"
                ),
                {"hash": "1" * 64, "user": user[0], "at": AT},
            )
        assert version == "0004"
        assert [tuple(r) for r in kept] == [("bed-4", "token:abc123def456")]
        assert [tuple(r) for r in tokens] == [("abc123def456", "staff")]
        assert user[1] == 0  # the server default for failed_logins
        with pytest.raises(IntegrityError, match=r"(?i)unique"):
            async with db.engine.begin() as conn:
                await conn.execute(
                    text(
                        "INSERT INTO users (username, role, created_at)"
                        " VALUES ('alice', 'admin', :at)"
                    ),
                    {"at": AT},
                )
        with pytest.raises(IntegrityError, match=r"(?i)foreign key"):
            async with db.engine.begin() as conn:
                await conn.execute(
                    text(
                        "INSERT INTO user_sessions (id, token_hash, user_id, method, created_at,"
                        " expires_at) VALUES ('s2', :hash, 999, 'password', :at, :at)"
                    ),
                    {"hash": "2" * 64, "at": AT},
                )
        await upgrade(db, "0002", down=True)  # the two tables go, rides and tokens stay
        async with db.engine.connect() as conn:
            tables = await conn.run_sync(lambda c: set(inspect(c).get_table_names()))
            rides = (await conn.execute(text("SELECT count(*) FROM rides"))).scalar()
        assert "users" not in tables and "user_sessions" not in tables
        assert rides == 1
    finally:
        await db.dispose()


async def test_0004_adds_the_traffic_tables_and_keeps_every_ride(database: DatabaseTarget) -> None:
    db = database.database()
    try:
        await upgrade(db, "0002")
        await add_ride(db, key="bed-4", hash="h1", by="token:staff1")
        await upgrade(db, "0004")
        hold = (
            "INSERT INTO traffic_holds (robot_id, resource, direction, since)"
            " VALUES ('tow-1', 'slot:lobby-1', 0, :at)"
        )
        plan = (
            "INSERT INTO traffic_plans (robot_id, order_id, order_update_id, released_edges,"
            " urgent, order_json, updated_at) VALUES ('tow-1', 'ride-1-abc', 2, 1, 1, '{}', :at)"
        )
        async with db.engine.begin() as conn:
            await conn.execute(text(hold), {"at": AT})
            await conn.execute(text(plan), {"at": AT})
        async with db.engine.connect() as conn:
            holds = (
                await conn.execute(text("SELECT robot_id, resource, direction FROM traffic_holds"))
            ).all()
            plans = (
                await conn.execute(text("SELECT order_id, released_edges FROM traffic_plans"))
            ).all()
            rides = (await conn.execute(text("SELECT idempotency_key FROM rides"))).all()
        assert [tuple(r) for r in holds] == [("tow-1", "slot:lobby-1", 0)]
        assert [tuple(r) for r in plans] == [("ride-1-abc", 1)]
        assert [tuple(r) for r in rides] == [("bed-4",)]
        with pytest.raises(IntegrityError):  # one hold per robot and resource
            async with db.engine.begin() as conn:
                await conn.execute(text(hold), {"at": AT})
        await upgrade(db, "0002", down=True)
        async with db.engine.connect() as conn:
            tables = await conn.run_sync(lambda c: set(inspect(c).get_table_names()))
        assert not {"traffic_holds", "traffic_plans"} & tables
        assert "rides" in tables
    finally:
        await db.dispose()


async def test_0006_moves_the_failure_counts_to_names_and_back(database: DatabaseTarget) -> None:
    db = database.database()
    user = (
        "INSERT INTO users (username, role, password_hash, failed_logins, locked_until,"
        " created_at) VALUES (:name, 'staff', '$argon2id$x', :failed, :until, :at)"
    )
    try:
        await upgrade(db, "0005")
        async with db.engine.begin() as conn:
            for name, failed, until in (("ann", 2, None), ("ben", 0, AT), ("cy", 0, None)):
                await conn.execute(
                    text(user), {"name": name, "failed": failed, "until": until, "at": AT}
                )
        await db.migrate()  # to head
        async with db.engine.begin() as conn:
            version = (await conn.execute(text("SELECT version_num FROM alembic_version"))).scalar()
            moved = (
                await conn.execute(
                    text(
                        "SELECT username, failed_logins, locked_until IS NOT NULL"
                        " FROM sign_in_failures ORDER BY username"
                    )
                )
            ).all()
            columns = await conn.run_sync(
                lambda c: {col["name"] for col in inspect(c).get_columns("users")}
            )
            await conn.execute(
                text(
                    "INSERT INTO sign_in_failures (username, failed_logins, last_failed_at)"
                    " VALUES ('nobody', 3, :at)"
                ),
                {"at": AT},
            )
        assert version == "0006"  # the head
        assert [tuple(r) for r in moved] == [("ann", 2, False), ("ben", 0, True)]
        assert not {"failed_logins", "locked_until"} & columns
        assert {"username", "password_hash", "disabled_at"} <= columns
        await upgrade(db, "0005", down=True)
        async with db.engine.connect() as conn:
            back = (
                await conn.execute(
                    text(
                        "SELECT username, failed_logins, locked_until IS NOT NULL"
                        " FROM users ORDER BY username"
                    )
                )
            ).all()
            tables = await conn.run_sync(lambda c: set(inspect(c).get_table_names()))
        assert [tuple(r) for r in back] == [("ann", 2, False), ("ben", 0, True), ("cy", 0, False)]
        assert "sign_in_failures" not in tables
    finally:
        await db.dispose()
