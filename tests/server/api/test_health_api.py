"""/healthz, /readyz and /metrics (Prometheus text format)."""

from __future__ import annotations

from prometheus_client.parser import text_string_to_metric_families
from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap


async def test_health_readiness_and_metrics(database: DatabaseTarget, ward: HospitalMap) -> None:
    async with running(database, ward) as kit:
        assert (await kit.http.get("/healthz")).json() == {"status": "ok"}
        ready = (await kit.http.get("/readyz")).json()
        assert ready == {"status": "ready", "database": database.dialect, "map": "test-ward"}
        for _ in range(3):
            await kit.request_ride("Lobby", "Ward A", priority="urgent")
        r = await kit.http.get("/metrics")
        assert r.headers["content-type"].startswith("text/plain")
        samples = {
            (s.name, tuple(sorted(s.labels.items()))): s.value
            for family in text_string_to_metric_families(r.text)
            for s in family.samples
        }
        assert samples[("towfleet_rides_created_total", (("priority", "urgent"),))] == 3.0
        assert samples[("towfleet_rides", (("status", "queued"),))] == 3.0
        created = (("handler", "create_ride"), ("method", "POST"), ("status", "201"))
        assert samples[("towfleet_http_requests_total", created)] == 3.0


async def test_cors_is_closed_unless_origins_are_configured(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    preflight = {"Origin": "https://dash.hospital.example", "Access-Control-Request-Method": "POST"}
    async with running(database, ward) as kit:
        r = await kit.http.options("/api/v1/rides", headers=preflight)
        assert "access-control-allow-origin" not in r.headers
    async with running(database, ward, cors_origins=["https://dash.hospital.example"]) as kit:
        r = await kit.http.options(
            "/api/v1/rides",
            headers={**preflight, "Access-Control-Request-Headers": "authorization"},
        )
        assert r.headers["access-control-allow-origin"] == "https://dash.hospital.example"
        other = await kit.http.options(
            "/api/v1/rides", headers={**preflight, "Origin": "https://evil.example"}
        )
        assert "access-control-allow-origin" not in other.headers
