"""Alembic migrations of the dispatcher's schema (a package so installs carry them)."""
