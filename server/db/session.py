"""The database handle: URL normalisation, engine, read/write sessions, migrations.

``Database.write()`` is the one way to change data. On SQLite it also takes an
in-process lock, because SQLite has a single writer and its busy handler sleeps
in steps of up to 100 ms: queueing writers on an ``asyncio.Lock`` keeps p99
latency low and makes read-modify-write sequences (assignment) serial. On
PostgreSQL writes run concurrently and the services lock rows instead
(``SELECT ... FOR UPDATE``).
"""

from __future__ import annotations

import asyncio
import fcntl
import re
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import IO, Any, TypeVar

from sqlalchemy import create_engine, event, text
from sqlalchemy.engine import Connection, Engine, make_url
from sqlalchemy.exc import ArgumentError
from sqlalchemy.ext.asyncio import (
    AsyncEngine,
    AsyncSession,
    async_sessionmaker,
    create_async_engine,
)

from protocol.errors import TowFleetError

MIGRATIONS_INI = Path(__file__).with_name("alembic.ini")
T = TypeVar("T")
_SCHEMA_NAME = re.compile(r"^[a-z_][a-z0-9_]{0,62}$")


class DatabaseUrlError(TowFleetError, ValueError):
    """A database URL the service cannot use; the message names the setting."""


def normalize_database_url(url: str) -> str:
    """Map the plain forms to their async drivers.

    ``sqlite:///PATH`` -> ``sqlite+aiosqlite:///PATH`` and ``postgresql://...`` (or
    ``postgres://``) -> ``postgresql+asyncpg://...``; explicit async forms pass through.
    """
    raw = url.strip()
    if raw.startswith("postgres://"):
        raw = "postgresql://" + raw.removeprefix("postgres://")
    try:
        parsed = make_url(raw)
    except ArgumentError:
        raise DatabaseUrlError(
            f"database URL {url!r} is not a URL; use sqlite:///PATH or "
            "postgresql://USER@HOST:PORT/DB"
        ) from None
    backend, _, driver = parsed.drivername.partition("+")
    wanted = {"sqlite": "aiosqlite", "postgresql": "asyncpg"}.get(backend)
    if wanted is None:
        raise DatabaseUrlError(
            f"database URL scheme {parsed.drivername!r} is not supported; "
            "use sqlite:///PATH or postgresql://USER@HOST:PORT/DB"
        )
    if driver and driver != wanted:
        raise DatabaseUrlError(
            f"database URL driver {driver!r} is not async; drop it (the service picks {wanted})"
        )
    if backend == "sqlite" and parsed.database in (None, "", ":memory:"):
        raise DatabaseUrlError("a SQLite database URL needs a file path: sqlite:///PATH")
    return parsed.set(drivername=f"{backend}+{wanted}").render_as_string(hide_password=False)


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    # WAL: readers never block the writer; NORMAL sync is durable across process crashes.
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute("PRAGMA busy_timeout=5000")
    cur.close()


class SecondServerError(TowFleetError, RuntimeError):
    """A second ``towfleet serve`` on a SQLite file another one serves."""


class Database:
    """An async engine plus the sessions the services use."""

    def __init__(self, url: str, *, schema: str | None = None, echo: bool = False) -> None:
        self.url = normalize_database_url(url)
        self.dialect = make_url(self.url).get_backend_name()
        if schema is not None and not _SCHEMA_NAME.match(schema):
            raise DatabaseUrlError(f"database schema {schema!r} must match {_SCHEMA_NAME.pattern}")
        self.schema = schema if self.dialect == "postgresql" else None
        self.engine: AsyncEngine = create_async_engine(
            self.url, echo=echo, **self._engine_options()
        )
        if self.dialect == "sqlite":
            event.listen(self.engine.sync_engine, "connect", _sqlite_pragmas)
        self.sessions = async_sessionmaker(self.engine, expire_on_commit=False)
        self._write_lock = asyncio.Lock() if self.dialect == "sqlite" else None
        self._sync_engine: Engine | None = None  # SQLite: for ``run_write`` (made on first use)

    def _engine_options(self) -> dict[str, Any]:
        if self.dialect == "sqlite":
            db_path = make_url(self.url).database
            if db_path:
                Path(db_path).parent.mkdir(parents=True, exist_ok=True)
            # Every session here ends in COMMIT or ROLLBACK itself, and pysqlite opens no
            # transaction for a SELECT: the pool's reset-on-return ROLLBACK would only cost
            # one more round trip to the aiosqlite thread per session.
            return {"pool_size": 8, "max_overflow": 8, "pool_reset_on_return": None}
        options: dict[str, Any] = {"pool_size": 10, "max_overflow": 10, "pool_pre_ping": True}
        if self.schema:
            options["connect_args"] = {"server_settings": {"search_path": self.schema}}
        return options

    @asynccontextmanager
    async def read(self) -> AsyncIterator[AsyncSession]:
        async with self.sessions() as session:
            yield session

    @asynccontextmanager
    async def write(self) -> AsyncIterator[AsyncSession]:
        """A transaction committed on exit, rolled back on error."""
        if self._write_lock is None:
            async with self.sessions.begin() as session:
                yield session
            return
        async with self._write_lock, self.sessions.begin() as session:
            yield session

    async def run_write(self, fn: Callable[[Connection], T]) -> T:
        """Run ``fn`` on a plain connection in one transaction, committed on return.

        For a write of several statements on a hot path. On SQLite, aiosqlite takes
        a hop to its thread and back for every cursor, execute, fetch and close
        (eight per ride request), which cost more CPU than SQLite itself; here the
        whole transaction is one hop to a worker thread, serialised with the other
        writers. On PostgreSQL it runs on the async connection (asyncpg, no threads).
        """
        if self._write_lock is None:
            async with self.engine.begin() as conn:
                return await conn.run_sync(fn)
        async with self._write_lock:
            return await asyncio.to_thread(self._run_sync_write, fn)

    def _run_sync_write(self, fn: Callable[[Connection], T]) -> T:
        if self._sync_engine is None:
            url = make_url(self.url).set(drivername="sqlite")
            engine = create_engine(url, pool_size=1, max_overflow=0)
            event.listen(engine, "connect", _sqlite_pragmas)
            self._sync_engine = engine
        with self._sync_engine.begin() as conn:
            return fn(conn)

    async def migrate(self) -> None:
        """Apply the Alembic migrations up to head (idempotent, safe to run at each start).

        Processes starting together take turns: an advisory lock on PostgreSQL, a lock
        file beside the database on SQLite (whose DDL alembic cannot run in a transaction).
        """
        if self.dialect != "sqlite":
            await self._migrate()
            return
        lock_path = Path(f"{make_url(self.url).database}.migrate-lock")
        with lock_path.open("a") as lock:
            await asyncio.to_thread(fcntl.flock, lock.fileno(), fcntl.LOCK_EX)
            try:
                await self._migrate()
            finally:
                fcntl.flock(lock.fileno(), fcntl.LOCK_UN)

    async def _migrate(self) -> None:
        async with self.engine.begin() as conn:
            if self.dialect == "postgresql":
                # Two processes starting together (serve + tokens create) take turns.
                await conn.execute(text("SELECT pg_advisory_xact_lock(4711471147)"))
                if self.schema:
                    await conn.execute(text(f'CREATE SCHEMA IF NOT EXISTS "{self.schema}"'))
            await conn.run_sync(_upgrade_to_head)

    def claim_sole_server(self) -> IO[str] | None:
        """SQLite serves one dispatcher: hold a lock file beside it while serving.

        Returns the open lock file (closing it releases the claim); None on PostgreSQL,
        where replicas share the database (server.cluster). Raises
        ``SecondServerError`` if another process holds the claim.
        """
        if self.dialect != "sqlite":
            return None
        path = f"{make_url(self.url).database}.serve-lock"
        lock = open(path, "a")  # noqa: SIM115 - held open for the life of the server
        try:
            fcntl.flock(lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            raise SecondServerError(
                f"SQLite database {make_url(self.url).database} is already served by another "
                "towfleet serve; SQLite serves one replica: run several on PostgreSQL "
                "(docs/deployment.md)"
            ) from None
        return lock

    async def ping(self) -> None:
        async with self.engine.connect() as conn:
            await conn.execute(text("SELECT 1"))

    async def dispose(self) -> None:
        await self.engine.dispose()
        if self._sync_engine is not None:
            self._sync_engine.dispose()
            self._sync_engine = None


def _upgrade_to_head(connection: Connection) -> None:
    # Imported here: alembic is only needed at start-up, not by every importer of Database.
    from alembic import command
    from alembic.config import Config

    config = Config(str(MIGRATIONS_INI))
    config.set_main_option("script_location", str(MIGRATIONS_INI.parent / "migrations"))
    config.attributes["connection"] = connection
    command.upgrade(config, "head")
