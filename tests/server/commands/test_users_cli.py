"""``towfleet users ...``: passwords from stdin, never flags; ended sessions purged."""

from __future__ import annotations

import asyncio
import io
from datetime import timedelta
from pathlib import Path

import pytest
from server_kit import DatabaseTarget
from sqlalchemy import select

from cli.main import main
from server.accounts import LoginPolicy, Refused, SignedIn, sign_in
from server.db.models import User, UserSession, utcnow

PASSWORD = "correct horse battery staple"


def _stdin(monkeypatch: pytest.MonkeyPatch, text: str) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO(text))


async def _try(database: DatabaseTarget, name: str, password: str) -> SignedIn | Refused:
    db = database.database()
    try:
        async with db.write() as session:
            return await sign_in(session, name, password, policy=LoginPolicy(slowdown_s=0))
    finally:
        await db.dispose()


async def _stored(database: DatabaseTarget, name: str) -> User:
    db = database.database()
    try:
        async with db.read() as session:
            return (await session.scalars(select(User).where(User.username == name))).one()
    finally:
        await db.dispose()


def test_users_are_created_listed_repassworded_and_disabled(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    database = DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")
    url = ["--database-url", database.url]
    _stdin(monkeypatch, PASSWORD + "\n")
    assert main(["users", "create", "alice", "--role", "admin", "--password-stdin", *url]) == 0
    assert "created admin user alice" in capsys.readouterr().out
    stored = asyncio.run(_stored(database, "alice"))
    assert stored.password_hash is not None and stored.password_hash.startswith("$argon2id$")
    assert PASSWORD not in stored.password_hash
    assert isinstance(asyncio.run(_try(database, "alice", PASSWORD)), SignedIn)
    assert isinstance(asyncio.run(_try(database, "alice", "wrong password!")), Refused)

    assert main(["users", "list", *url]) == 0
    listing = capsys.readouterr().out.splitlines()
    assert listing[0].split() == [
        "name", "role", "sign-in", "state", "failed", "locked_until", "last_login"
    ]  # fmt: skip
    assert listing[1].split()[:6] == ["alice", "admin", "password", "active", "1", "-"]

    _stdin(monkeypatch, "a new long passphrase\n")
    assert main(["users", "set-password", "alice", "--password-stdin", *url]) == 0
    assert isinstance(asyncio.run(_try(database, "alice", PASSWORD)), Refused)
    assert isinstance(asyncio.run(_try(database, "alice", "a new long passphrase")), SignedIn)

    assert main(["users", "disable", "alice", *url]) == 0
    refused = asyncio.run(_try(database, "alice", "a new long passphrase"))
    assert (
        isinstance(refused, Refused) and refused.error.reason == "the account 'alice' is disabled"
    )
    capsys.readouterr()
    assert main(["users", "list", *url]) == 0
    assert capsys.readouterr().out.splitlines()[1].split()[3] == "disabled"


def test_bad_names_passwords_and_missing_terminals_are_refused_clearly(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    url = ["--database-url", f"sqlite:///{tmp_path / 'towfleet.db'}"]
    _stdin(monkeypatch, "short\n")
    assert main(["users", "create", "bob", "--role", "staff", "--password-stdin", *url]) == 2
    assert "password: a password must be 12 to 256 characters (this one is 5)" in (
        capsys.readouterr().err
    )
    _stdin(monkeypatch, PASSWORD + "\n")
    assert main(["users", "create", "Bob Smith", "--role", "staff", "--password-stdin", *url]) == 2
    assert "username: username 'Bob Smith' must be 1-48 lowercase" in capsys.readouterr().err
    _stdin(monkeypatch, "")  # not a terminal, and no --password-stdin
    assert main(["users", "create", "bob", "--role", "staff", *url]) == 2
    assert "no terminal to ask the password on; pipe it in with --password-stdin" in (
        capsys.readouterr().err
    )
    assert main(["users", "create", "bob", "--role", "staff", "--password", PASSWORD, *url]) == 2
    err = capsys.readouterr().err
    assert "--password: a password is never taken from a flag" in err
    assert PASSWORD not in err
    assert main(["users", "disable", "nobody", *url]) == 2
    assert "no user named 'nobody'; see `towfleet users list`" in capsys.readouterr().err


def test_a_longer_password_sharing_the_first_256_characters_is_wrong(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    database = DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")
    longest = "p" * 256
    _stdin(monkeypatch, longest + "\n")
    url = ["--database-url", database.url]
    assert main(["users", "create", "hal", "--role", "staff", "--password-stdin", *url]) == 0
    assert isinstance(asyncio.run(_try(database, "hal", longest)), SignedIn)
    assert isinstance(asyncio.run(_try(database, "hal", longest + "p")), Refused)


async def _ended(database: DatabaseTarget, *, hours_ago: dict[str, float]) -> list[str]:
    """Back-date the named sessions' ends; returns the ids left in the table."""
    db = database.database()
    try:
        async with db.write() as session:
            for session_id, hours in hours_ago.items():
                row = await session.get(UserSession, session_id)
                assert row is not None
                row.revoked_at = utcnow() - timedelta(hours=hours)
        async with db.read() as session:
            return sorted((await session.scalars(select(UserSession.id))).all())
    finally:
        await db.dispose()


@pytest.mark.slow
def test_purge_sessions_deletes_sessions_ended_long_enough_ago(
    database: DatabaseTarget, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    url = ["--database-url", database.url]
    if database.schema:
        monkeypatch.setenv("TOWFLEET_DATABASE_SCHEMA", database.schema)
    _stdin(monkeypatch, PASSWORD + "\n")
    assert main(["users", "create", "ivy", "--role", "staff", "--password-stdin", *url]) == 0
    signed = [asyncio.run(_try(database, "ivy", PASSWORD)) for _ in range(3)]
    ids = [s.session_id for s in signed if isinstance(s, SignedIn)]
    assert len(ids) == 3
    assert asyncio.run(_ended(database, hours_ago={ids[0]: 30.0, ids[1]: 2.0})) == sorted(ids)
    capsys.readouterr()
    assert main(["users", "purge-sessions", *url]) == 0  # 24 h by default
    assert capsys.readouterr().out.startswith("deleted 1 ended sessions (ended 24 h ago or more)")
    assert asyncio.run(_ended(database, hours_ago={})) == sorted(ids[1:])
    assert main(["users", "purge-sessions", "--older-than-hours", "1", *url]) == 0
    assert asyncio.run(_ended(database, hours_ago={})) == [ids[2]]  # the live one stays
    with pytest.raises(SystemExit) as bad:
        main(["users", "purge-sessions", "--older-than-hours", "soon", *url])
    assert bad.value.code == 2
    assert "not a number of hours: 'soon'" in capsys.readouterr().err
