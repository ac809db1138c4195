"""/healthz, /readyz and /metrics (Prometheus text format, behind a token)."""

from __future__ import annotations

from prometheus_client.parser import text_string_to_metric_families
from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap


async def test_health_readiness_and_metrics(database: DatabaseTarget, ward: HospitalMap) -> None:
    async with running(database, ward) as kit:
        assert (await kit.http.get("/healthz")).json() == {"status": "ok"}
        ready = (await kit.http.get("/readyz")).json()
        replica = {"replica": ready.get("replica")} if database.dialect == "postgresql" else {}
        assert ready == {"status": "ready", "database": database.dialect, "map": "test-ward",
                         "fleet_loops": "leader", **replica}  # fmt: skip
        assert database.dialect == "sqlite" or ready["replica"].isdigit()
        for _ in range(3):
            await kit.request_ride("Lobby", "Ward A", priority="urgent")
        r = await kit.http.get("/metrics", headers=kit.auth("admin"))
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


async def test_metrics_need_an_admin_token_or_the_metrics_token(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    scraper = "prometheus-scrape-" + "s" * 24
    async with running(database, ward, metrics_token=scraper) as kit:
        bare = await kit.http.get("/metrics")
        assert bare.status_code == 401 and bare.headers["www-authenticate"] == "Bearer"
        assert bare.json()["message"] == "a valid bearer token is required"
        staff = await kit.http.get("/metrics", headers=kit.auth("staff"))
        assert staff.status_code == 403
        assert staff.json()["detail"] == "this needs the admin role; the token is staff"
        wrong = await kit.http.get("/metrics", headers={"Authorization": f"Bearer {scraper}x"})
        assert wrong.status_code == 401
        for headers in (kit.auth("admin"), {"Authorization": f"Bearer {scraper}"}):
            r = await kit.http.get("/metrics", headers=headers)
            assert r.status_code == 200 and "towfleet_rides_created_total" in r.text
