"""/openapi.json as generated clients read it: short operation ids, every error declared,
examples that a dispatcher on the default map accepts."""

from __future__ import annotations

from typing import Any

import pytest
from server_kit import DatabaseTarget, running

from maps import DEMO_HOSPITAL
from protocol.hospital_map import HospitalMap, load_map

OPERATIONS = {
    ("post", "/api/v1/rides"): "rides-create",
    ("get", "/api/v1/rides"): "rides-list",
    ("get", "/api/v1/rides/{ride_id}"): "rides-read",
    ("post", "/api/v1/rides/{ride_id}/cancel"): "rides-cancel",
    ("post", "/api/v1/rides/{ride_id}/retry-docking"): "rides-retry-docking",
    ("get", "/api/v1/robots"): "robots-list",
    ("post", "/api/v1/robots"): "robots-create",
    ("get", "/api/v1/robots/{robot_id}"): "robots-read",
    ("post", "/api/v1/robots/{robot_id}/pause"): "robots-pause",
    ("post", "/api/v1/robots/{robot_id}/resume"): "robots-resume",
    ("post", "/api/v1/robots/{robot_id}/estop"): "robots-estop",
    ("post", "/api/v1/robots/{robot_id}/release"): "robots-release",
    ("post", "/api/v1/robots/{robot_id}/charge"): "robots-charge",
    ("post", "/api/v1/robots/{robot_id}/out-of-service"): "robots-take-out-of-service",
    ("post", "/api/v1/robots/{robot_id}/in-service"): "robots-put-in-service",
    ("get", "/api/v1/map"): "map-read",
    ("get", "/api/v1/map/stations"): "map-list-stations",
    ("get", "/api/v1/map/lanes"): "map-list-lanes",
    ("get", "/api/v1/routes/preview"): "routes-preview",
    ("post", "/api/v1/auth/login"): "auth-login",
    ("post", "/api/v1/auth/logout"): "auth-logout",
    ("get", "/api/v1/auth/me"): "auth-read-me",
    ("get", "/api/v1/auth/oidc/login"): "auth-oidc-login",
    ("get", "/api/v1/auth/oidc/callback"): "auth-oidc-callback",
    ("post", "/api/v1/auth/oidc/handoffs"): "auth-create-handoff",
    ("post", "/api/v1/auth/oidc/handoffs/{nonce}/claim"): "auth-claim-handoff",
    ("get", "/api/v1/users"): "users-list",
    ("get", "/api/v1/traffic"): "traffic-read",
    ("get", "/healthz"): "health-read",
    ("get", "/readyz"): "health-read-readiness",
    ("get", "/metrics"): "health-read-metrics",
}
ERROR_MODEL = {"$ref": "#/components/schemas/ErrorPublic"}


def _operations(schema: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    return {(m, p): op for p, ops in schema["paths"].items() for m, op in ops.items()}


def _errors(operation: dict[str, Any]) -> set[int]:
    return {int(code) for code in operation["responses"] if code.startswith("4")}


async def test_operation_ids_are_short_and_stable(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(sqlite_only, ward) as kit:
        schema = (await kit.http.get("/openapi.json")).json()
    assert {key: op["operationId"] for key, op in _operations(schema).items()} == OPERATIONS


async def test_every_error_status_is_declared_with_the_error_model(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(sqlite_only, ward) as kit:
        schema = (await kit.http.get("/openapi.json")).json()
    operations = _operations(schema)
    for (method, path), operation in operations.items():
        for code in _errors(operation):
            declared = operation["responses"][str(code)]["content"]["application/json"]
            assert declared["schema"] == ERROR_MODEL, (method, path, code)
        if path.startswith("/api/v1"):
            assert {401, 403, 429} <= _errors(operation), (method, path)
            assert "Retry-After" in operation["responses"]["429"]["headers"]
        if operation.get("parameters") or "requestBody" in operation:
            assert 422 in _errors(operation), (method, path)
        if "requestBody" in operation:
            assert {408, 413} <= _errors(operation), (method, path)
        if "{" in path:
            assert 404 in _errors(operation), (method, path)
    assert _errors(operations[("post", "/api/v1/rides/{ride_id}/cancel")]) >= {409}
    assert _errors(operations[("post", "/api/v1/robots/{robot_id}/estop")]) >= {409}
    registered = operations[("post", "/api/v1/robots")]["responses"]
    assert registered["201"]["description"] and registered["200"]["description"] == (
        "an existing robot renamed"
    )
    error = schema["components"]["schemas"]["ErrorPublic"]
    assert set(error["required"]) == {"detail", "message"}
    assert "HTTPValidationError" not in schema["components"]["schemas"]


@pytest.mark.slow  # loads and routes the whole demo hospital, about 1 s
async def test_the_schema_examples_are_accepted_on_the_default_map(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, load_map(DEMO_HOSPITAL)) as kit:
        schema = (await kit.http.get("/openapi.json")).json()
        examples = schema["components"]["schemas"]["RideCreate"]["examples"]
        assert len(examples) == 2
        for example in examples:
            r = await kit.http.post("/api/v1/rides", json=example, headers=kit.auth())
            assert r.status_code == 201, r.text
            assert (r.json()["pickup"], r.json()["destination"]) == (
                example["pickup"],
                example["destination"],
            )
        robot = schema["components"]["schemas"]["RobotCreate"]["examples"][0]
        first = await kit.http.post("/api/v1/robots", json=robot, headers=kit.auth("admin"))
        again = await kit.http.post("/api/v1/robots", json=robot, headers=kit.auth("admin"))
        assert (first.status_code, again.status_code) == (201, 200)
