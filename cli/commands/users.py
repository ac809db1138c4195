"""``towfleet users create|list|disable|set-password|purge-sessions``: people who sign in.

A password is asked on the terminal (twice), or read as one line from standard
input with ``--password-stdin`` (``printf '%s\\n' "$PW" | towfleet users create ...``);
never from a flag, where it would show in the process list and shell history.
Only its Argon2 hash is stored.
"""

from __future__ import annotations

import argparse
import getpass
import sys

from cli.commands.serve import settings_from
from cli.commands.tokens import database_of, run_db
from cli.errors import CliError
from server.accounts import (
    USER_ROLES,
    check_password,
    create_user,
    disable_user,
    failures_of,
    list_users,
    purge_ended,
    set_password,
)
from server.db.models import SignInFailure, User, utcnow
from server.db.session import Database
from server.domain.errors import InvalidRequest, NotFound


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="users_command", metavar="ACTION", required=True)
    create = sub.add_parser("create", help="create a person's account (password asked)")
    create.add_argument("name", metavar="NAME", help="the sign-in name, e.g. alice")
    create.add_argument("--role", required=True, choices=USER_ROLES)
    listing = sub.add_parser("list", help="list accounts, with failed sign-ins and locks")
    disable = sub.add_parser("disable", help="stop an account signing in; ends its sessions")
    disable.add_argument("name", metavar="NAME")
    password = sub.add_parser(
        "set-password", help="a new password (ends the sessions, lifts a lock)"
    )
    password.add_argument("name", metavar="NAME")
    purge = sub.add_parser(
        "purge-sessions",
        help="delete sessions that ended (expired or signed out) and old sign-in failures",
    )
    purge.add_argument(
        "--older-than-hours",
        type=_hours,
        default=None,
        metavar="H",
        help="only sessions that ended at least H hours ago "
        "(default: TOWFLEET_SESSION_RETENTION_HOURS, 24; 0: every ended one)",
    )
    purge.add_argument(
        "--lockout-s",
        type=float,
        default=None,
        metavar="S",
        help="the dispatcher's TOWFLEET_LOGIN_LOCKOUT_S: failure counts older than this "
        "are forgotten already (default: from the environment)",
    )
    for p in (create, password):
        p.add_argument(
            "--password-stdin",
            action="store_true",
            help="read the password as one line from standard input",
        )
        # Refused with a reason, and its value swallowed: never echoed in an error.
        p.add_argument("--password", nargs="?", const="", default=None, help=argparse.SUPPRESS)
    for p in (create, listing, disable, password, purge):
        p.add_argument(
            "--database-url",
            metavar="URL",
            help="sqlite:///PATH or postgresql://USER@HOST:PORT/DB (TOWFLEET_DATABASE_URL)",
        )
    create.set_defaults(run=run_create)
    listing.set_defaults(run=run_list)
    disable.set_defaults(run=run_disable)
    password.set_defaults(run=run_set_password)
    purge.set_defaults(run=run_purge)


def _hours(text: str) -> float:
    try:
        hours = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of hours: {text!r}") from None
    if not 0 <= hours < float("inf"):
        raise argparse.ArgumentTypeError(f"hours must be 0 or more, got {text}")
    return hours


def read_password(args: argparse.Namespace) -> str:
    """The new password from stdin (``--password-stdin``) or asked twice on the terminal."""
    if args.password is not None:
        raise CliError(
            "--password: a password is never taken from a flag (the process list and shell "
            "history would show it); use --password-stdin or answer the prompt"
        )
    if args.password_stdin:
        password = sys.stdin.readline().rstrip("\r\n")
    elif not sys.stdin.isatty():
        raise CliError("no terminal to ask the password on; pipe it in with --password-stdin")
    else:
        password = getpass.getpass(f"password for {args.name}: ")
        if getpass.getpass("again: ") != password:
            raise CliError("the two passwords differ; nothing was changed")
    try:
        return check_password(password)
    except InvalidRequest as exc:
        raise CliError(f"password: {exc.reason}") from None


def _refused(exc: InvalidRequest | NotFound) -> CliError:
    if isinstance(exc, NotFound):
        return CliError(f"no user named {exc.key!r}; see `towfleet users list`")
    return CliError(f"{exc.field}: {exc.reason}")


def run_create(args: argparse.Namespace) -> int:
    db = database_of(args)
    password = read_password(args)

    async def work(db: Database) -> None:
        async with db.write() as session:
            await create_user(session, args.name, role=args.role, password=password)

    try:
        run_db(db, work)
    except InvalidRequest as exc:
        raise _refused(exc) from None
    print(f"created {args.role} user {args.name}; they sign in at POST /api/v1/auth/login")
    return 0


def _state(user: User, failure: SignInFailure | None) -> str:
    if user.disabled_at is not None:
        return "disabled"
    if failure is not None and failure.locked_until is not None and failure.locked_until > utcnow():
        return "locked"
    return "active"


def _row(u: User, f: SignInFailure | None) -> tuple[str, ...]:
    until = f.locked_until if f is not None else None
    return (
        u.username,
        u.role,
        "oidc" if u.oidc_subject else "password",
        _state(u, f),
        str(f.failed_logins if f is not None else 0),
        until.isoformat(timespec="seconds") if until else "-",
        u.last_login_at.isoformat(timespec="seconds") if u.last_login_at else "-",
    )


def run_list(args: argparse.Namespace) -> int:
    db = database_of(args)

    async def work(db: Database) -> list[tuple[str, ...]]:
        async with db.read() as session:
            users = await list_users(session)
            failures = await failures_of(session, [u.username for u in users])
            return [_row(u, failures.get(u.username)) for u in users]

    rows = run_db(db, work)
    header = ("name", "role", "sign-in", "state", "failed", "locked_until", "last_login")
    print("{:<24} {:<6} {:<8} {:<8} {:<6} {:<25} {}".format(*header))
    for row in rows:
        print("{:<24} {:<6} {:<8} {:<8} {:<6} {:<25} {}".format(*row))
    return 0


def run_disable(args: argparse.Namespace) -> int:
    db = database_of(args)

    async def work(db: Database) -> None:
        async with db.write() as session:
            await disable_user(session, args.name)

    try:
        run_db(db, work)
    except NotFound as exc:
        raise _refused(exc) from None
    print(f"disabled user {args.name}; their sessions have ended")
    return 0


def run_set_password(args: argparse.Namespace) -> int:
    db = database_of(args)
    password = read_password(args)

    async def work(db: Database) -> None:
        async with db.write() as session:
            await set_password(session, args.name, password)

    try:
        run_db(db, work)
    except (InvalidRequest, NotFound) as exc:
        raise _refused(exc) from None
    print(f"new password set for {args.name}; their sessions have ended and any lock is lifted")
    return 0


def run_purge(args: argparse.Namespace) -> int:
    db = database_of(args)
    settings = settings_from(
        {"session_retention_hours": args.older_than_hours, "login_lockout_s": args.lockout_s}
    )
    hours, lockout_s = settings.session_retention_hours, settings.login_lockout_s

    async def work(db: Database) -> tuple[int, int]:
        async with db.write() as session:
            return await purge_ended(session, keep_s=hours * 3600.0, lockout_s=lockout_s)

    sessions, failures = run_db(db, work)
    print(
        f"deleted {sessions} ended sessions (ended {hours:g} h ago or more) "
        f"and {failures} forgotten sign-in failure counts"
    )
    return 0
