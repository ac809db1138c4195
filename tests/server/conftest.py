"""Fixtures for the dispatcher's tests: a database on SQLite AND PostgreSQL, a running app.

``database`` is parametrised: every test using it runs once per backend. The
PostgreSQL run uses a fresh schema per test, dropped afterwards. Without a
reachable server it is skipped, unless ``TOWFLEET_REQUIRE_POSTGRES=1`` (CI),
then it fails.
"""

from __future__ import annotations

import asyncio
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

import pytest
from server_kit import DatabaseTarget

from protocol.hospital_map import HospitalMap, load_map

POSTGRES_URL = os.environ.get(
    "TOWFLEET_TEST_POSTGRES_URL", "postgresql://postgres@127.0.0.1:5432/test"
)
REQUIRE_POSTGRES = os.environ.get("TOWFLEET_REQUIRE_POSTGRES") == "1"
WARD_MAP = Path(__file__).parent / "maps" / "ward.yaml"


async def _pg(sql: str) -> None:
    import asyncpg

    conn = await asyncpg.connect(POSTGRES_URL, timeout=3)
    try:
        await conn.execute(sql)
    finally:
        await conn.close()


@pytest.fixture(scope="session")
def postgres_reason() -> str | None:
    """None when PostgreSQL answers, else why not."""
    try:
        asyncio.run(_pg("SELECT 1"))
    except Exception as exc:
        return f"PostgreSQL at {POSTGRES_URL} unreachable: {exc}"
    return None


@pytest.fixture(params=["sqlite", "postgresql"])
def database(
    request: pytest.FixtureRequest, tmp_path: Path, postgres_reason: str | None
) -> Iterator[DatabaseTarget]:
    if request.param == "sqlite":
        yield DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")
        return
    if postgres_reason is not None:
        if REQUIRE_POSTGRES:
            pytest.fail(f"TOWFLEET_REQUIRE_POSTGRES=1 but {postgres_reason}")
        pytest.skip(postgres_reason)
    schema = f"towfleet_test_{secrets.token_hex(5)}"
    try:
        yield DatabaseTarget(POSTGRES_URL, schema)
    finally:
        asyncio.run(_pg(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))


@pytest.fixture(scope="session")
def ward() -> HospitalMap:
    return load_map(WARD_MAP)
