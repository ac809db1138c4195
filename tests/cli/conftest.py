"""Maps the command tests read: the shipped demo hospital and a small inline floor."""

from __future__ import annotations

import pytest

from maps import DEMO_HOSPITAL
from protocol.hospital_map import HospitalMap, load_map, parse_map
from tests.web.maps import small_map_document


@pytest.fixture(scope="session")
def demo_map() -> HospitalMap:
    return load_map(DEMO_HOSPITAL)


@pytest.fixture
def small_map() -> HospitalMap:
    return parse_map(small_map_document(), "small-map")
