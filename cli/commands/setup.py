"""``towfleet setup``: a deployment's first start, and every start after it (idempotent).

Migrates the database, then, in ``--credentials-dir``:

* ``<robot>.token`` for each of ``--agents``: an agent token (kept while still valid);
* ``dashboard.token``: a viewer token, the dashboard's read-only credential;

each written once (mode 0600), for the other services to read with
``TOWFLEET_<NAME>_FILE``. With ``--admin NAME`` and no admin account yet, it creates
one: its password is ``TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD``, or else generated and
printed once, here and never again. docker-compose.yml runs this as its ``init``
service, so ``docker compose up`` needs nothing run before it.
"""

from __future__ import annotations

import argparse
import os
import secrets
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.ext.asyncio import AsyncSession

from cli.commands.tokens import database_of, run_db
from cli.errors import CliError
from server.accounts import check_password, check_username, create_user, list_users
from server.db.session import Database
from server.domain.errors import InvalidRequest, Unauthenticated
from server.security import ROBOT_ID, authenticate_token, create_token

PASSWORD_VARIABLE = "TOWFLEET_BOOTSTRAP_ADMIN_PASSWORD"
DASHBOARD_FILE = "dashboard.token"
# Every environment variable setup reads beyond the dispatcher's settings.
ENVIRONMENT = (PASSWORD_VARIABLE,)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--credentials-dir", metavar="DIR", type=Path, required=True,
        help="where the agents' and the dashboard's token files go",
    )  # fmt: skip
    parser.add_argument(
        "--agents", metavar="ID,ID,...", default="",
        help="robot ids that get an agent token file each",
    )  # fmt: skip
    parser.add_argument(
        "--admin", metavar="NAME",
        help=f"create this admin account if there is no admin yet (password: ${PASSWORD_VARIABLE}"
        ", or generated and printed once)",
    )  # fmt: skip
    parser.add_argument(
        "--database-url", metavar="URL",
        help="sqlite:///PATH or postgresql://USER@HOST:PORT/DB (TOWFLEET_DATABASE_URL)",
    )  # fmt: skip
    parser.set_defaults(run=run)


@dataclass
class Plan:
    """What to create: token files (name -> role, robot) and maybe the first admin."""

    files: dict[str, tuple[str, str | None]]
    admin: str | None
    admin_password: str | None
    report: list[str] = field(default_factory=list)
    created_admin: bool = False
    generated_password: str | None = None


def plan_of(args: argparse.Namespace) -> Plan:
    robots = [r.strip() for r in args.agents.split(",") if r.strip()]
    for robot in robots:
        if not ROBOT_ID.match(robot):
            raise CliError(f"--agents: robot id {robot!r} must match {ROBOT_ID.pattern}")
    files: dict[str, tuple[str, str | None]] = {f"{r}.token": ("agent", r) for r in robots}
    files[DASHBOARD_FILE] = ("viewer", None)
    password = os.environ.get(PASSWORD_VARIABLE) or None
    try:
        if args.admin:
            check_username(args.admin)
        if password is not None:
            check_password(password)
    except InvalidRequest as exc:
        where = "--admin" if exc.field == "username" else PASSWORD_VARIABLE
        raise CliError(f"{where}: {exc.reason}") from None
    return Plan(files=files, admin=args.admin, admin_password=password)


def _write_secret(path: Path, value: str) -> None:
    """Write ``value`` to ``path`` readable by this user only, whole or not at all."""
    partial = path.with_name(f".{path.name}.partial")
    fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(value + "\n")
    partial.replace(path)


async def _still_valid(session: AsyncSession, path: Path) -> bool:
    if not path.exists():
        return False
    try:
        await authenticate_token(session, path.read_text().strip())
    except Unauthenticated:
        return False  # revoked, or from another database: replace it
    return True


async def _apply(db: Database, plan: Plan, directory: Path) -> None:
    async with db.write() as session:
        for name, (role, robot) in plan.files.items():
            path = directory / name
            if await _still_valid(session, path):
                plan.report.append(f"kept {path} ({role})")
                continue
            row, token = await create_token(session, role=role, robot_id=robot, label="setup")
            _write_secret(path, token)
            plan.report.append(f"wrote {path} ({role} token {row.id})")
        if plan.admin is None:
            return
        admins = [u.username for u in await list_users(session) if u.role == "admin"]
        if admins:
            plan.report.append(f"admin accounts exist ({', '.join(admins)}); none created")
            return
        password = plan.admin_password
        if password is None:
            password = plan.generated_password = secrets.token_urlsafe(18)
        await create_user(session, plan.admin, role="admin", password=password)
        plan.created_admin = True
        plan.report.append(f"created admin account {plan.admin!r}")


def run(args: argparse.Namespace) -> int:
    plan = plan_of(args)
    directory: Path = args.credentials_dir
    if not directory.is_dir():
        raise CliError(f"--credentials-dir: {directory} is not a directory")
    if not os.access(directory, os.W_OK):
        raise CliError(f"--credentials-dir: {directory} is not writable by this user")
    db = database_of(args)
    run_db(db, lambda db: _apply(db, plan, directory))
    for line in plan.report:
        print(f"setup: {line}")
    if plan.generated_password is not None:
        print(
            f"setup: the password of {plan.admin!r} is shown this once, change it after "
            f"signing in (towfleet users set-password {plan.admin}): "
            f"{plan.generated_password}"
        )
    elif plan.created_admin:
        print(f"setup: the password of {plan.admin!r} is {PASSWORD_VARIABLE}'s")
    return 0
