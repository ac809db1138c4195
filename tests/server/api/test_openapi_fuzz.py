"""Schemathesis against /openapi.json: no generated request, valid or not, gets a 5xx.

The server runs in its own thread (schemathesis calls it synchronously); examples
per operation are kept small so the whole fuzz stays within seconds.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator

import pytest
import schemathesis
import uvicorn
from hypothesis import HealthCheck, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.core.result import Err
from server_kit import DatabaseTarget, free_port, make_tokens

from protocol.hospital_map import HospitalMap
from server.app import create_app
from server.settings import Settings

pytestmark = pytest.mark.slow  # schemathesis fuzzing

EXAMPLES = 8  # per operation and generation mode


@pytest.fixture
def served(database: DatabaseTarget, ward: HospitalMap) -> Iterator[tuple[str, str]]:
    """(base URL, admin token) of a dispatcher in a background thread."""
    tokens = asyncio.run(make_tokens(database, []))
    settings_ = Settings(
        database_url=database.url, database_schema=database.schema, access_log=False
    )
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(create_app(settings_, hospital=ward), port=port, log_level="error")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started and thread.is_alive():
        threading.Event().wait(0.02)
    try:
        yield f"http://127.0.0.1:{port}", tokens["admin"]
    finally:
        server.should_exit = True
        thread.join(10)


def test_no_generated_request_gets_a_server_error(served: tuple[str, str]) -> None:
    url, token = served
    schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
    operations = []
    for result in schema.get_all_operations():
        if isinstance(result, Err):
            raise result.err()  # an operation the schema does not define validly
        operations.append(result.ok())
    assert len(operations) >= 18
    seen: list[tuple[str, str, int]] = []
    for operation in operations:
        for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):

            @settings(
                max_examples=EXAMPLES,
                deadline=None,
                database=None,
                derandomize=True,
                suppress_health_check=list(HealthCheck),
            )
            @given(case=operation.as_strategy(mode))
            def check(case: schemathesis.Case) -> None:
                response = case.call(base_url=url, headers={"Authorization": f"Bearer {token}"})
                seen.append((case.method, case.path, response.status_code))
                assert response.status_code < 500, (case.method, case.formatted_path, response.text)

            try:
                check()
            except Unsatisfiable:
                # An operation without inputs (GET /healthz) has no invalid request to make.
                assert mode is GenerationMode.NEGATIVE, operation.label
    assert len(seen) >= 2 * len(operations)
    assert {code for *_, code in seen} >= {200, 422}
