"""Initial schema: robots, rides, audit log, API tokens, agent event marks.

Revision ID: 0001
Revises:
Create Date: 2025-01-01
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from server.db.models import ACTIVE_STATUS_SQL, UTCDateTime

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "robots",
        sa.Column("id", sa.String(64), primary_key=True),
        sa.Column("name", sa.String(128), nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("status_reason", sa.String(500)),
        sa.Column("ride_id", sa.Integer),
        sa.Column("charger", sa.String(64)),
        sa.Column("battery_soc", sa.Float),
        sa.Column("pose_x_m", sa.Float),
        sa.Column("pose_y_m", sa.Float),
        sa.Column("pose_yaw_rad", sa.Float),
        sa.Column("mode", sa.String(32)),
        sa.Column("speed_mps", sa.Float),
        sa.Column("cross_track_m", sa.Float),
        sa.Column("last_seen_at", UTCDateTime),
        sa.Column("created_at", UTCDateTime, nullable=False),
        sa.Column("updated_at", UTCDateTime, nullable=False),
    )
    op.create_table(
        "rides",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("priority", sa.String(8), nullable=False),
        sa.Column("priority_rank", sa.SmallInteger, nullable=False),
        sa.Column("pickup", sa.String(64), nullable=False),
        sa.Column("destination", sa.String(64), nullable=False),
        sa.Column("wheelchair_model", sa.String(64)),
        sa.Column("patient_ref", sa.String(64)),
        sa.Column("robot_id", sa.String(64), sa.ForeignKey("robots.id")),
        sa.Column("failure_reason", sa.String(500)),
        sa.Column("order_id", sa.String(64)),
        sa.Column("dock_node_index", sa.Integer),
        sa.Column("dock_node_id", sa.String(64)),
        sa.Column("undock_node_index", sa.Integer),
        sa.Column("undock_node_id", sa.String(64)),
        sa.Column("towing_distance_m", sa.Float),
        sa.Column("idempotency_key", sa.String(128), unique=True),
        sa.Column("request_hash", sa.String(64)),
        sa.Column("created_by", sa.String(64), nullable=False),
        sa.Column("created_at", UTCDateTime, nullable=False),
        sa.Column("updated_at", UTCDateTime, nullable=False),
    )
    op.create_index("ix_rides_queue", "rides", ["status", "priority_rank", "id"])
    op.create_index("ix_rides_robot_id", "rides", ["robot_id"])
    op.create_index(
        "uq_rides_one_active_robot",
        "rides",
        ["robot_id"],
        unique=True,
        sqlite_where=sa.text(ACTIVE_STATUS_SQL),
        postgresql_where=sa.text(ACTIVE_STATUS_SQL),
    )
    op.create_table(
        "audit_log",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("entity", sa.String(8), nullable=False),
        sa.Column("entity_id", sa.String(64), nullable=False),
        sa.Column("from_status", sa.String(16)),
        sa.Column("to_status", sa.String(16), nullable=False),
        sa.Column("actor", sa.String(80), nullable=False),
        sa.Column("reason", sa.String(500)),
        sa.Column("at", UTCDateTime, nullable=False),
    )
    op.create_index("ix_audit_entity", "audit_log", ["entity", "entity_id", "id"])
    op.create_table(
        "api_tokens",
        sa.Column("id", sa.String(32), primary_key=True),
        sa.Column("token_hash", sa.String(64), nullable=False, unique=True),
        sa.Column("role", sa.String(8), nullable=False),
        sa.Column("robot_id", sa.String(64)),
        sa.Column("label", sa.String(128)),
        sa.Column("created_at", UTCDateTime, nullable=False),
        sa.Column("revoked_at", UTCDateTime),
    )
    op.create_table(
        "agent_event_marks",
        sa.Column("robot_id", sa.String(64), primary_key=True),
        sa.Column("agent_session", sa.String(64), nullable=False),
        sa.Column("seq", sa.Integer, nullable=False),
        sa.Column("updated_at", UTCDateTime, nullable=False),
    )


def downgrade() -> None:
    op.drop_table("agent_event_marks")
    op.drop_table("api_tokens")
    op.drop_index("ix_audit_entity", table_name="audit_log")
    op.drop_table("audit_log")
    op.drop_index("uq_rides_one_active_robot", table_name="rides")
    op.drop_index("ix_rides_robot_id", table_name="rides")
    op.drop_index("ix_rides_queue", table_name="rides")
    op.drop_table("rides")
    op.drop_table("robots")
