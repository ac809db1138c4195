"""``towfleet tokens create|list|revoke``: bearer tokens, stored as SHA-256 hashes only.

``create`` prints the new token once, as the last word of its last line, so a
script can take it with ``| tail -n1 | awk '{print $NF}'``.
"""

from __future__ import annotations

import argparse
import asyncio
from collections.abc import Awaitable, Callable
from typing import TypeVar

from cli.commands.serve import settings_from, shown_url
from cli.errors import CliError
from server.db.session import Database, DatabaseUrlError
from server.domain.errors import DomainError, InvalidRequest
from server.security import ROLES, create_token, list_tokens, revoke_token

T = TypeVar("T")


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="tokens_command", metavar="ACTION", required=True)
    create = sub.add_parser("create", help="create a token and print it once")
    create.add_argument("--role", required=True, choices=ROLES)
    create.add_argument(
        "--robot", metavar="ID", help="the robot id an agent token is for (agent role only)"
    )
    create.add_argument(
        "--label", metavar="TEXT", help="a note to recognise the token by (no secrets)"
    )
    listing = sub.add_parser("list", help="list tokens (ids, roles, never the tokens)")
    revoke = sub.add_parser("revoke", help="revoke a token by its id")
    revoke.add_argument("token_id")
    for p in (create, listing, revoke):
        p.add_argument(
            "--database-url",
            metavar="URL",
            help="sqlite:///PATH or postgresql://USER@HOST:PORT/DB (TOWFLEET_DATABASE_URL)",
        )
    create.set_defaults(run=run_create)
    listing.set_defaults(run=run_list)
    revoke.set_defaults(run=run_revoke)


def database_of(args: argparse.Namespace) -> Database:
    settings = settings_from({"database_url": args.database_url})
    try:
        return Database(settings.resolved_database_url(), schema=settings.database_schema)
    except DatabaseUrlError as exc:
        raise CliError(f"--database-url: {exc}") from None


def run_db(db: Database, work: Callable[[Database], Awaitable[T]]) -> T:
    async def main() -> T:
        try:
            await db.migrate()
            return await work(db)
        finally:
            await db.dispose()

    try:
        return asyncio.run(main())
    except (CliError, DomainError):
        raise
    except Exception as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CliError(f"database {shown_url(db.url)}: {reason}") from None


def run_create(args: argparse.Namespace) -> int:
    db = database_of(args)

    async def work(db: Database) -> tuple[str, str]:
        async with db.write() as session:
            row, token = await create_token(
                session, role=args.role, robot_id=args.robot, label=args.label
            )
            return row.id, token

    try:
        token_id, token = run_db(db, work)
    except InvalidRequest as exc:
        raise CliError(f"--{exc.field}: {exc.reason}") from None
    robot = f" for robot {args.robot}" if args.robot else ""
    print(f"created {args.role} token {token_id}{robot}; it is shown once, store it now")
    print(f"token: {token}")
    return 0


def run_list(args: argparse.Namespace) -> int:
    db = database_of(args)

    async def work(db: Database) -> list[tuple[str, ...]]:
        async with db.read() as session:
            return [
                (
                    t.id,
                    t.role,
                    t.robot_id or "-",
                    "revoked" if t.revoked_at else "active",
                    t.created_at.isoformat(timespec="seconds"),
                    t.label or "",
                )
                for t in await list_tokens(session)
            ]

    rows = run_db(db, work)
    print("id            role   robot        state    created                    label")
    for row in rows:
        print("{:<13} {:<6} {:<12} {:<8} {:<26} {}".format(*row))
    return 0


def run_revoke(args: argparse.Namespace) -> int:
    db = database_of(args)

    async def work(db: Database) -> bool:
        async with db.write() as session:
            return await revoke_token(session, args.token_id)

    if not run_db(db, work):
        raise CliError(f"no active token with id {args.token_id!r}")
    print(f"revoked token {args.token_id}")
    return 0
