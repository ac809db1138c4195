"""Every role boundary: 401 without a token, 403 for the wrong role, agents only on their link."""

from __future__ import annotations

import pytest
from server_kit import DatabaseTarget, running
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from protocol.hospital_map import HospitalMap

# (method, path) -> the least role allowed; admin may do everything staff may, and
# staff everything a viewer may (read).
REQUIRED: dict[tuple[str, str], str] = {
    ("GET", "/api/v1/rides"): "viewer",
    ("POST", "/api/v1/rides"): "staff",
    ("GET", "/api/v1/rides/{ride_id}"): "viewer",
    ("POST", "/api/v1/rides/{ride_id}/cancel"): "staff",
    ("POST", "/api/v1/rides/{ride_id}/retry-docking"): "staff",
    ("GET", "/api/v1/robots"): "viewer",
    ("POST", "/api/v1/robots"): "admin",
    ("GET", "/api/v1/robots/{robot_id}"): "viewer",
    ("POST", "/api/v1/robots/{robot_id}/pause"): "staff",
    ("POST", "/api/v1/robots/{robot_id}/estop"): "staff",
    ("POST", "/api/v1/robots/{robot_id}/resume"): "admin",
    ("POST", "/api/v1/robots/{robot_id}/release"): "admin",
    ("POST", "/api/v1/robots/{robot_id}/charge"): "admin",
    ("POST", "/api/v1/robots/{robot_id}/out-of-service"): "admin",
    ("POST", "/api/v1/robots/{robot_id}/in-service"): "admin",
    ("GET", "/api/v1/map"): "viewer",
    ("GET", "/api/v1/map/stations"): "viewer",
    ("GET", "/api/v1/map/lanes"): "viewer",
    ("GET", "/api/v1/traffic"): "viewer",
    ("GET", "/api/v1/routes/preview"): "viewer",
    ("GET", "/metrics"): "admin",  # or TOWFLEET_METRICS_TOKEN
    ("POST", "/api/v1/auth/logout"): "viewer",  # a session's; 422 for a machine token
    ("GET", "/api/v1/auth/me"): "viewer",
    ("GET", "/api/v1/users"): "admin",
    # a dashboard's own credential registers and claims OIDC sign-in handoffs
    ("POST", "/api/v1/auth/oidc/handoffs"): "viewer",
    ("POST", "/api/v1/auth/oidc/handoffs/{nonce}/claim"): "viewer",
}
PUBLIC = {("GET", "/healthz"), ("GET", "/readyz")}
# no token: a username and password, or the identity provider's redirects
SIGN_IN = {
    ("POST", "/api/v1/auth/login"),
    ("GET", "/api/v1/auth/oidc/login"),
    ("GET", "/api/v1/auth/oidc/callback"),
}
BODIES = {
    "/api/v1/rides": {"pickup": "Lobby", "destination": "Ward A"},
    "/api/v1/robots": {"id": "tow-9", "name": "Tow 9"},
}


def _concrete(path: str) -> str:
    return (
        path.replace("{ride_id}", "1").replace("{robot_id}", "tow-1").replace("{nonce}", "A" * 43)
    )


async def test_each_http_route_refuses_missing_tokens_and_wrong_roles(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        routes = {
            (method.upper(), path)
            for path, operations in kit.app.openapi()["paths"].items()
            for method in operations
        }
        assert routes - PUBLIC - SIGN_IN == set(REQUIRED), "a route without a documented role"
        for (method, path), least in REQUIRED.items():
            url = _concrete(path) + ("?from=Lobby&to=Ward%20A" if "preview" in path else "")
            body = BODIES.get(path)
            bare = await kit.http.request(method, url, json=body)
            assert bare.status_code == 401, (method, path)
            assert bare.json()["detail"] == "a valid bearer token is required"
            assert bare.headers["www-authenticate"] == "Bearer"
            agent = await kit.http.request(method, url, json=body, headers=kit.auth("tow-1"))
            assert agent.status_code == 403, (method, path)
            assert agent.json()["detail"].endswith("the token is agent")
            viewer = await kit.http.request(method, url, json=body, headers=kit.auth("viewer"))
            if least == "viewer":
                assert viewer.status_code not in (401, 403), (method, path, viewer.text)
            else:
                assert viewer.status_code == 403, (method, path)
                assert viewer.json()["detail"].endswith("role; the token is viewer")
            staff = await kit.http.request(method, url, json=body, headers=kit.auth("staff"))
            if least == "admin":
                assert staff.status_code == 403, (method, path)
                assert staff.json()["detail"] == "this needs the admin role; the token is staff"
            else:
                assert staff.status_code not in (401, 403), (method, path, staff.text)
            admin = await kit.http.request(method, url, json=body, headers=kit.auth("admin"))
            assert admin.status_code not in (401, 403), (method, path, admin.text)
        for method, path in PUBLIC:
            assert (await kit.http.request(method, path)).status_code == 200


async def _close_code(url: str, token: str | None) -> tuple[int, str]:
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    async with connect(url, additional_headers=headers, proxy=None) as ws:
        with pytest.raises(ConnectionClosed) as closed:
            await ws.recv()
            await ws.recv()
    assert closed.value.rcvd is not None
    return closed.value.rcvd.code, closed.value.rcvd.reason


async def test_the_agent_link_admits_only_the_agent_token_of_that_robot(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1", "tow-2")) as kit:
        link = f"ws://127.0.0.1:{kit.port}/api/v1/agents/tow-2/link"
        code, reason = await _close_code(link, kit.tokens["tow-1"])
        assert (code, reason) == (4403, "this token is for robot 'tow-1', not 'tow-2'")
        code, reason = await _close_code(link, kit.tokens["staff"])
        assert code == 4403 and "needs an agent token" in reason
        code, _ = await _close_code(link, None)
        assert code == 4401


async def test_the_event_stream_needs_a_staff_or_admin_token(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        events = f"ws://127.0.0.1:{kit.port}/api/v1/events"
        assert (await _close_code(events, None))[0] == 4401
        code, reason = await _close_code(f"{events}?token={kit.tokens['tow-1']}", None)
        assert code == 4403 and reason.endswith("the token is agent")
