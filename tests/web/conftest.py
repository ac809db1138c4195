"""Shared fixtures for the dashboard tests."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator

import pytest
import viser

from protocol.hospital_map import HospitalMap, parse_map
from tests.web.live_dispatcher import free_port
from tests.web.maps import small_map_document


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    """A viser server of its own on a free port, quiet on stdout."""
    with contextlib.redirect_stdout(io.StringIO()):
        srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield srv
    srv.stop()


@pytest.fixture
def small_map() -> HospitalMap:
    return parse_map(small_map_document(), "small-map")
