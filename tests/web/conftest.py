"""Shared fixtures for the dashboard tests."""

from __future__ import annotations

import pytest

from protocol.hospital_map import HospitalMap, parse_map
from tests.web.maps import small_map_document


@pytest.fixture
def small_map() -> HospitalMap:
    return parse_map(small_map_document(), "small-map")
