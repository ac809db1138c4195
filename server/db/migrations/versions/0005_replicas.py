"""Replicas: several ``towfleet serve`` processes on one PostgreSQL database.

``replicas`` numbers the processes (the number keys each one's liveness lock),
``agent_links`` says which replica holds each robot's link, ``link_outbox`` carries
orders to the replica that holds the robot, and ``fleet_events`` carries event-stream
events to the other replicas' subscribers (server.cluster, docs/deployment.md).
On SQLite, which serves one replica, those stay empty. ``vda_orders`` keeps the
last order the VDA 5050 bridge sent each vehicle, so a bridge that starts again
(a restart, a new leader) follows the vehicle's running order.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-22
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from server.db.models import UTCDateTime

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "replicas",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("name", sa.String(80), nullable=False),
        sa.Column("started_at", UTCDateTime, nullable=False),
    )
    op.create_table(
        "agent_links",
        sa.Column("robot_id", sa.String(64), primary_key=True),
        sa.Column("replica", sa.Integer, nullable=False),
        sa.Column("transport", sa.String(16), nullable=False),
        sa.Column("since", UTCDateTime, nullable=False),
    )
    op.create_table(
        "link_outbox",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("replica", sa.Integer, nullable=False, index=True),
        sa.Column("robot_id", sa.String(64), nullable=False),
        sa.Column("kind", sa.String(16), nullable=False),
        sa.Column("body", sa.Text, nullable=False),
        sa.Column("created_at", UTCDateTime, nullable=False),
    )
    op.create_table(
        "fleet_events",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("replica", sa.Integer, nullable=False),
        sa.Column("type", sa.String(32), nullable=False),
        sa.Column("data", sa.Text, nullable=False),
        sa.Column("at", UTCDateTime, nullable=False, index=True),
    )
    op.create_table(
        "vda_orders",
        sa.Column("robot_id", sa.String(64), primary_key=True),
        sa.Column("order_id", sa.String(64), nullable=False),
        sa.Column("order_json", sa.Text, nullable=False),
        sa.Column("sent_at", UTCDateTime, nullable=False),
    )


def downgrade() -> None:
    op.drop_table("vda_orders")
    op.drop_table("fleet_events")
    op.drop_table("link_outbox")
    op.drop_table("agent_links")
    op.drop_table("replicas")
