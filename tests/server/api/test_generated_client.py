"""A client generated from /openapi.json by openapi-python-client works against the server.

The generator runs as a subprocess on the schema file (no network); the generated
package is imported from ``tmp_path`` and used against a dispatcher on loopback:
its functions are named by the operation ids, its errors parse into ``ErrorPublic``.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap

pytestmark = pytest.mark.slow  # generating and importing a client package, about 2 s

CONFIG = "package_name_override: towfleet_client\npost_hooks: []\n"  # no ruff on the output


def _generate(schema: str, into: Path) -> None:
    spec, config = into / "openapi.json", into / "config.yaml"
    spec.write_text(schema)
    config.write_text(CONFIG)
    command = [sys.executable, "-m", "openapi_python_client", "generate", "--path", str(spec)]
    command += ["--output-path", str(into / "towfleet_client"), "--meta", "none"]
    done = subprocess.run(
        [*command, "--config", str(config)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr


def _module(name: str) -> Any:
    return importlib.import_module(f"towfleet_client.{name}")


@pytest.fixture
def fresh_package() -> Iterator[None]:
    """Each run imports its own generated package, not one left by the last run."""
    yield
    for name in [n for n in sys.modules if n.split(".")[0] == "towfleet_client"]:
        del sys.modules[name]


async def test_a_generated_client_creates_reads_and_gets_typed_errors(
    sqlite_only: DatabaseTarget,
    ward: HospitalMap,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    fresh_package: None,
) -> None:
    async with running(sqlite_only, ward) as kit:
        _generate((await kit.http.get("/openapi.json")).text, tmp_path)
        monkeypatch.syspath_prepend(str(tmp_path))
        client = _module("client").AuthenticatedClient(base_url=kit.url, token=kit.tokens["staff"])
        models = _module("models")
        create, read = _module("api.rides.rides_create"), _module("api.rides.rides_read")
        body = models.RideCreate(pickup="Lobby", destination="Ward A")
        async with client:
            created = await create.asyncio_detailed(client=client, body=body)
            assert created.status_code == 201
            ride = created.parsed
            assert isinstance(ride, models.RidePublic) and ride.status == models.RideStatus.QUEUED
            again = await read.asyncio(ride.id, client=client)
            assert isinstance(again, models.RideDetail)
            assert (again.id, again.pickup, again.destination) == (ride.id, "Lobby", "Ward A")
            bad = models.RideCreate(pickup="Ward Z", destination="Ward A")
            refused = await create.asyncio_detailed(client=client, body=bad)
            missing = await read.asyncio_detailed("99999", client=client)
    assert refused.status_code == 422 and isinstance(refused.parsed, models.ErrorPublic)
    assert refused.parsed.message.startswith("pickup: unknown station 'Ward Z' (known: ")
    (item,) = refused.parsed.detail
    assert isinstance(item, models.ErrorItem) and item.loc == ["body", "pickup"]
    assert item.type_ == "unknown_station"
    assert missing.status_code == 404 and missing.parsed.message == "ride 99999 not found"
