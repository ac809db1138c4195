"""``towfleet tokens create|list|revoke`` and ``towfleet serve`` start-up errors."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from server_kit import DatabaseTarget

from cli.main import main
from server.domain.errors import Unauthenticated
from server.security import authenticate_token


def _use(database: DatabaseTarget, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    if database.schema:
        monkeypatch.setenv("TOWFLEET_DATABASE_SCHEMA", database.schema)
    return ["--database-url", database.url]


async def _role_of(database: DatabaseTarget, token: str) -> str:
    db = database.database()
    try:
        async with db.read() as session:
            return (await authenticate_token(session, token)).role
    finally:
        await db.dispose()


def test_create_prints_the_token_once_as_the_last_word_and_revoke_ends_it(
    database: DatabaseTarget, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    url = _use(database, monkeypatch)
    assert main(["tokens", "create", "--role", "agent", "--robot", "tow-3", *url]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    token = lines[-1].split()[-1]
    token_id = lines[0].split()[3]
    assert (
        lines[0]
        == f"created agent token {token_id} for robot tow-3; it is shown once, store it now"
    )
    assert asyncio.run(_role_of(database, token)) == "agent"
    assert main(["tokens", "list", *url]) == 0
    listing = capsys.readouterr().out
    assert token_id in listing and "tow-3" in listing and token not in listing
    assert main(["tokens", "revoke", token_id, *url]) == 0
    with pytest.raises(Unauthenticated):
        asyncio.run(_role_of(database, token))
    assert main(["tokens", "revoke", token_id, *url]) == 2
    assert f"no active token with id {token_id!r}" in capsys.readouterr().err


def test_bad_arguments_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = ["--database-url", f"sqlite:///{tmp_path / 't.db'}"]
    assert main(["tokens", "create", "--role", "agent", *db]) == 2
    assert capsys.readouterr().err.strip() == (
        "towfleet tokens: error: --robot: an agent token needs --robot ID"
    )
    assert main(["tokens", "create", "--role", "staff", "--database-url", "mysql://h/db"]) == 2
    assert "database URL scheme 'mysql' is not supported" in capsys.readouterr().err
    assert main(["serve", "--map", str(tmp_path / "nope.yaml"), *db]) == 2
    assert capsys.readouterr().err.strip().endswith("nope.yaml: no such map file")
    ward = Path(__file__).resolve().parents[1] / "maps" / "ward.yaml"
    refused = ["--database-url", "postgresql://nobody@127.0.0.1:1/none"]
    assert main(["serve", "--map", str(ward), *refused]) == 2
    err = capsys.readouterr().err
    assert err.startswith("towfleet serve: error: database postgresql") and "Traceback" not in err
    assert main(["serve", "--port", "70000", *db]) == 2
    assert "--port / TOWFLEET_PORT: Input should be less than or equal to 65535" in (
        capsys.readouterr().err
    )


def test_tokens_never_reach_the_logs() -> None:
    import logging

    from cli.commands.serve import RedactTokens

    record = logging.LogRecord(
        "uvicorn.access",
        logging.INFO,
        __file__,
        1,
        '%s - "%s %s HTTP/%s" %d',
        ("127.0.0.1:5000", "GET", "/api/v1/events?token=tft_abc_SECRET&since=4", "1.1", 101),
        None,
    )
    assert RedactTokens().filter(record)
    assert record.getMessage() == (
        '127.0.0.1:5000 - "GET /api/v1/events?token=***&since=4 HTTP/1.1" 101'
    )
    bearer = logging.LogRecord(
        "x", logging.INFO, __file__, 1, "Authorization: Bearer tft_x_Y", (), None
    )
    RedactTokens().filter(bearer)
    assert bearer.getMessage() == "Authorization: Bearer ***"


def test_a_second_serve_on_a_sqlite_file_being_served_says_why_it_will_not_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from server.db.session import Database

    path = tmp_path / "t.db"
    serving = Database(f"sqlite:///{path}").claim_sole_server()  # as a running serve holds it
    ward = Path(__file__).resolve().parents[1] / "maps" / "ward.yaml"
    try:
        assert main(["serve", "--map", str(ward), "--database-url", f"sqlite:///{path}"]) == 2
    finally:
        assert serving is not None
        serving.close()
    assert capsys.readouterr().err.strip() == (
        f"towfleet serve: error: SQLite database {path} is already served by another "
        "towfleet serve; SQLite serves one replica: run several on PostgreSQL "
        "(docs/deployment.md)"
    )
