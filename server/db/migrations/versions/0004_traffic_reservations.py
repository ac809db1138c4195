"""Traffic reservations: each robot's released base and the resources it holds.

``traffic_plans`` keeps the order a robot drives with how much of it is released;
``traffic_holds`` the resources (tape segments, junction zones, station slots) it
holds. Both are rebuilt from the agents' reports while the dispatcher runs and
read back when it starts, so a restart grants nobody what another robot holds.

Revision ID: 0004
Revises: 0002
Create Date: 2026-12-22
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "traffic_plans",
        sa.Column("robot_id", sa.String(64), primary_key=True),
        sa.Column("order_id", sa.String(64), nullable=False),
        sa.Column("order_update_id", sa.Integer, nullable=False),
        sa.Column("released_edges", sa.Integer, nullable=False),
        sa.Column("urgent", sa.Integer, nullable=False, server_default="0"),
        sa.Column("order_json", sa.Text, nullable=False),
        sa.Column("updated_at", UTCDateTime, nullable=False),
    )
    op.create_table(
        "traffic_holds",
        sa.Column("robot_id", sa.String(64), primary_key=True),
        sa.Column("resource", sa.String(200), primary_key=True),
        sa.Column("direction", sa.SmallInteger, nullable=False),
        sa.Column("since", UTCDateTime, nullable=False),
    )


def downgrade() -> None:
    op.drop_table("traffic_holds")
    op.drop_table("traffic_plans")
