"""Scope Idempotency-Key to the caller: unique per (created_by, idempotency_key).

A key was unique across all callers, so one caller sending another's key and
body got the other's ride back as a replay. ``created_by`` names the caller's
token (``token:<id>``), so the unique index moves to the pair; existing rows
stay as they are (unique keys are unique per caller too).

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-22
"""

from __future__ import annotations

from collections.abc import Sequence

from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# 0001 declared the key ``unique=True`` without a name: PostgreSQL called it
# rides_idempotency_key_key; SQLite's has no name, so batch mode gives it this one.
SQLITE_NAMES = {"uq": "uq_%(table_name)s_%(column_0_name)s"}
PER_CALLER = "uq_rides_idempotency"


def _drop_global_key() -> None:
    if op.get_bind().dialect.name == "sqlite":
        # SQLite cannot drop a constraint: batch mode copies the rows into a rebuilt table.
        with op.batch_alter_table(
            "rides", recreate="always", naming_convention=SQLITE_NAMES
        ) as batch:
            batch.drop_constraint("uq_rides_idempotency_key", type_="unique")
    else:
        op.drop_constraint("rides_idempotency_key_key", "rides", type_="unique")


def upgrade() -> None:
    _drop_global_key()
    op.create_index(PER_CALLER, "rides", ["created_by", "idempotency_key"], unique=True)


def downgrade() -> None:
    # Fails if two callers have used the same key since: then there is no global key to restore.
    op.drop_index(PER_CALLER, table_name="rides")
    if op.get_bind().dialect.name == "sqlite":
        with op.batch_alter_table("rides", recreate="always") as batch:
            batch.create_unique_constraint("uq_rides_idempotency_key", ["idempotency_key"])
    else:
        op.create_unique_constraint("rides_idempotency_key_key", "rides", ["idempotency_key"])
