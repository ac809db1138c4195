"""Fixtures for the HTTP layer's tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from server_kit import DatabaseTarget


@pytest.fixture
def sqlite_only(tmp_path: Path) -> DatabaseTarget:
    """One SQLite database, for what does not depend on the backend (the schema, /docs):
    running those twice would only double their time on the shared two cores."""
    return DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")
