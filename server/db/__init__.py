"""Persistence: SQLAlchemy 2 async tables, the engine/session wrapper, Alembic migrations."""
