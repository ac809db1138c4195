"""DispatcherClient error mapping and Backoff, with httpx's mock transport."""

from __future__ import annotations

import json
import random
from collections.abc import Callable

import httpx
import pytest

from tests.web.maps import small_map_document
from web.client import (
    ApiError,
    Backoff,
    DispatcherClient,
    DispatcherError,
    DispatcherUnreachable,
    error_reason,
)
from web.models import RideRequest

Handler = Callable[[httpx.Request], httpx.Response]


def client_with(handler: Handler) -> DispatcherClient:
    return DispatcherClient(
        "http://dispatcher.test:8000/", token="s3cret", transport=httpx.MockTransport(handler)
    )


def test_backoff_doubles_up_to_its_cap_and_resets() -> None:
    backoff = Backoff(initial_s=0.25, factor=2.0, max_s=2.0, jitter=0.0)
    assert [backoff.next_delay_s() for _ in range(6)] == [0.25, 0.5, 1.0, 2.0, 2.0, 2.0]
    backoff.reset()
    assert backoff.next_delay_s() == 0.25


def test_backoff_jitter_stays_within_its_band() -> None:
    backoff = Backoff(initial_s=1.0, factor=1.0, max_s=1.0, jitter=0.2)
    rng = random.Random(4)
    delays = [backoff.next_delay_s(rng) for _ in range(200)]
    assert 0.8 <= min(delays) < 0.85 and 1.15 < max(delays) <= 1.2


def test_error_reason_reads_fastapi_bodies() -> None:
    validation = {
        "detail": [
            {"loc": ["body", "pickup"], "msg": "Field required", "type": "missing"},
            {"loc": ["body", "priority"], "msg": "Input should be 'normal' or 'urgent'"},
        ]
    }
    assert (
        error_reason(validation)
        == "pickup: Field required; priority: Input should be 'normal' or 'urgent'"
    )
    assert error_reason({"detail": "no robot can reach Lab"}) == "no robot can reach Lab"
    # the dispatcher adds a one-line summary to its 422s; that is what a person reads
    dispatcher_422 = {
        "detail": [{"loc": ["body", "pickup"], "msg": "unknown"}],
        "message": "pickup: unknown station 'Ward Z'",
    }
    assert error_reason(dispatcher_422) == "pickup: unknown station 'Ward Z'"
    assert error_reason("Bad Gateway") == "Bad Gateway"


def test_events_url_carries_the_token_in_the_query() -> None:
    client = DispatcherClient("https://fleet.example.org/tf", token="a b/c")
    assert client.events_url() == "wss://fleet.example.org/tf/api/v1/events?token=a%20b%2Fc"


def test_bad_api_url_is_refused() -> None:
    with pytest.raises(ValueError, match="api_url must be http"):
        DispatcherClient("ftp://x", token=None)


async def test_create_ride_sends_the_persons_bearer_and_reports_422_reasons() -> None:
    seen: list[httpx.Request] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        return httpx.Response(422, json={"detail": "destination: unknown station 'Mars'"})

    client = client_with(handler)
    with pytest.raises(ApiError) as info:
        await client.create_ride(RideRequest(pickup="Lab", destination="Mars"), bearer="tfs_b")
    assert info.value.status_code == 422
    assert info.value.reason == "HTTP 422: destination: unknown station 'Mars'"
    (request,) = seen
    assert request.url.path == "/api/v1/rides"
    assert request.headers["authorization"] == "Bearer tfs_b"
    assert json.loads(request.content) == {
        "pickup": "Lab",
        "destination": "Mars",
        "priority": "normal",
    }
    await client.aclose()


async def test_unreachable_dispatcher_is_one_clear_error() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        raise httpx.ConnectError("connection refused")

    client = client_with(handler)
    with pytest.raises(
        DispatcherUnreachable, match=r"cannot reach the dispatcher at http://dispatcher.test:8000"
    ):
        await client.read_robots()
    await client.aclose()


async def test_changes_carry_the_callers_bearer_reads_the_clients_token() -> None:
    seen: list[tuple[str, str, str]] = []

    def handler(request: httpx.Request) -> httpx.Response:
        auth = request.headers.get("authorization", "")
        seen.append((request.method, request.url.raw_path.decode(), auth))
        if request.url.path.endswith("/rides"):
            return httpx.Response(200, json={"items": [], "next_cursor": None})
        return httpx.Response(200, json={"status": "accepted"})

    client = client_with(handler)
    await client.command_robot("tow/01", "release", bearer="tfs_alice")
    await client.read_rides()
    assert seen == [
        ("POST", "/api/v1/robots/tow%2F01/release", "Bearer tfs_alice"),
        ("GET", "/api/v1/rides?limit=100", "Bearer s3cret"),
    ]
    await client.aclose()


async def test_sign_in_answers_parse_and_a_lock_says_how_long() -> None:
    signed_in = {
        "access_token": "tfs_x",
        "token_type": "bearer",
        "username": "alice",
        "role": "admin",
        "expires_at": "2030-01-01T08:00:00Z",
    }
    answers = iter(
        [
            httpx.Response(200, json=signed_in),
            httpx.Response(401, json={"detail": "x", "message": "wrong username or password"}),
            httpx.Response(429, headers={"Retry-After": "42"}, json={"message": "locked"}),
        ]
    )
    bodies: list[dict[str, str]] = []

    def handler(request: httpx.Request) -> httpx.Response:
        assert "authorization" not in request.headers  # signing in sends no credential
        bodies.append(json.loads(request.content))
        return next(answers)

    client = client_with(handler)
    who = await client.login("alice", "pw")
    assert (who.username, who.role, who.is_admin) == ("alice", "admin", True)
    assert who.expires_at is not None and who.expires_at.hour == 8
    assert "tfs_x" not in repr(who)  # a bearer never reaches a log line through a repr
    with pytest.raises(ApiError, match="HTTP 401: wrong username or password") as wrong:
        await client.login("alice", "nope")
    assert wrong.value.status_code == 401
    with pytest.raises(ApiError, match="HTTP 429: locked") as locked:
        await client.login("alice", "nope")
    assert locked.value.retry_after_s == 42.0
    assert bodies[0] == {"username": "alice", "password": "pw"}
    await client.aclose()


async def test_snapshots_parse_and_report_unexpected_shapes() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        if request.url.path.endswith("/map"):
            return httpx.Response(200, json=small_map_document())
        if request.url.path.endswith("/robots"):
            return httpx.Response(200, json=[{"id": "a", "status": "idle", "future_field": 1}])
        return httpx.Response(200, json={"items": [{"id": "r1"}], "next_cursor": None})

    client = client_with(handler)
    assert (await client.read_map()).name == "web-test-floor"
    (robot,) = await client.read_robots()
    assert robot.id == "a" and robot.status == "idle"
    with pytest.raises(
        DispatcherError, match=r"GET /rides: unexpected answer at 0.status: Field required"
    ):
        await client.read_rides()
    await client.aclose()


async def test_an_invalid_map_names_the_field() -> None:
    bad = small_map_document()
    bad["lanes"][0]["rgb"] = [300, 0, 0]

    client = client_with(lambda request: httpx.Response(200, json=bad))
    with pytest.raises(DispatcherError, match=r"lanes\[0\]\.rgb"):
        await client.read_map()
    await client.aclose()
