"""Fixtures of the VDA 5050 tests: the standard's schemas and the third-party library."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from vda_npm import lib_dir, validators


@pytest.fixture(scope="session")
def vda_validators() -> dict[str, Any]:
    return validators()


@pytest.fixture(scope="session")
def vda_lib() -> Path:
    return lib_dir()
