"""Failed sign-ins per name: ``sign_in_failures`` replaces the users' own counters.

A name without an account is counted and locked exactly like one with an account,
so refusals tell nobody which names exist; the counters and locks of existing
accounts move to the new table. ``user_sessions.expires_at`` is indexed for the
purge of ended sessions.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-22
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime, utcnow

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    failures = op.create_table(
        "sign_in_failures",
        sa.Column("username", sa.String(64), primary_key=True),
        sa.Column("failed_logins", sa.Integer, nullable=False, server_default="0"),
        sa.Column("last_failed_at", UTCDateTime, nullable=False),
        sa.Column("locked_until", UTCDateTime),
    )
    op.create_index("ix_sign_in_failures_last_failed_at", "sign_in_failures", ["last_failed_at"])
    users = sa.table(
        "users",
        sa.column("username", sa.String),
        sa.column("failed_logins", sa.Integer),
        sa.column("locked_until", UTCDateTime),
    )
    counted = op.get_bind().execute(
        sa.select(users.c.username, users.c.failed_logins, users.c.locked_until).where(
            sa.or_(users.c.failed_logins > 0, users.c.locked_until.is_not(None))
        )
    )
    now = utcnow()
    rows = [
        {"username": u, "failed_logins": n, "locked_until": until, "last_failed_at": now}
        for u, n, until in counted
    ]
    if rows:
        op.bulk_insert(failures, rows)
    with op.batch_alter_table("users") as batch:
        batch.drop_column("failed_logins")
        batch.drop_column("locked_until")
    op.create_index("ix_user_sessions_expires_at", "user_sessions", ["expires_at"])


def downgrade() -> None:
    op.drop_index("ix_user_sessions_expires_at", table_name="user_sessions")
    with op.batch_alter_table("users") as batch:
        batch.add_column(sa.Column("failed_logins", sa.Integer, nullable=False, server_default="0"))
        batch.add_column(sa.Column("locked_until", UTCDateTime))
    # A name without an account had no counter before 0005: only accounts' are kept.
    op.execute(
        "UPDATE users SET failed_logins = (SELECT f.failed_logins FROM sign_in_failures f"
        " WHERE f.username = users.username), locked_until = (SELECT f.locked_until FROM"
        " sign_in_failures f WHERE f.username = users.username) WHERE username IN"
        " (SELECT username FROM sign_in_failures)"
    )
    op.drop_index("ix_sign_in_failures_last_failed_at", table_name="sign_in_failures")
    op.drop_table("sign_in_failures")
