"""Rate limits: token buckets on a fake clock, then 429 with Retry-After from a live server."""

from __future__ import annotations

import pytest
from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap
from server.api.limits import RateLimiter, retry_after
from server.schemas import ErrorPublic


class FakeClock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_a_bucket_admits_its_burst_then_one_request_per_refill() -> None:
    clock = FakeClock()
    limiter = RateLimiter(rate_per_s=2.0, burst=3, clock=clock)
    assert [limiter.take("a") for _ in range(3)] == [0.0, 0.0, 0.0]
    # empty: the next token is 1 / rate = 0.5 s away
    assert limiter.take("a") == pytest.approx(0.5)
    assert limiter.take("b") == 0.0  # every key has its own bucket
    clock.now_s += 0.25
    assert limiter.wait_s("a") == pytest.approx(0.25)
    clock.now_s += 0.25
    assert limiter.take("a") == 0.0 and limiter.take("a") == pytest.approx(0.5)
    clock.now_s += 60.0  # refills to the burst, never beyond
    assert [limiter.take("a") for _ in range(4)][-1] == pytest.approx(0.5)


def test_a_zero_rate_never_limits_and_memory_stays_bounded() -> None:
    clock = FakeClock()
    off = RateLimiter(rate_per_s=0.0, burst=1, clock=clock)
    assert all(off.take("a") == 0.0 for _ in range(1000))
    limiter = RateLimiter(rate_per_s=1.0, burst=2, max_keys=10, clock=clock)
    limiter.take("busy")
    limiter.take("busy")
    for n in range(100):
        limiter.take(f"scan-{n}")
    assert len(limiter._buckets) <= 10
    assert limiter.take("busy") == pytest.approx(1.0)  # still limited, not forgotten


def test_retry_after_is_whole_seconds_rounded_up() -> None:
    assert [retry_after(w) for w in (0.01, 1.0, 1.2, 59.5)] == ["1", "1", "2", "60"]


async def test_a_credential_over_its_rate_gets_429_with_retry_after(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, rate_limit_per_s=0.5, rate_limit_burst=3) as kit:
        codes = [(await kit.http.get("/api/v1/robots", headers=kit.auth())).status_code]
        codes += [(await kit.http.get("/api/v1/map", headers=kit.auth())).status_code]
        codes += [(await kit.http.get("/api/v1/rides", headers=kit.auth())).status_code]
        assert codes == [200, 200, 200]
        over = await kit.http.get("/api/v1/robots", headers=kit.auth())
        assert over.status_code == 429 and over.headers["retry-after"] == "2"
        assert ErrorPublic.model_validate(over.json()).message == (
            "this credential is over its 0.5 requests per second; retry after 2 s"
        )
        other = await kit.http.get("/api/v1/robots", headers=kit.auth("admin"))
        assert other.status_code == 200  # the limit is per credential


async def test_refused_credentials_from_one_address_are_slowed_not_valid_ones(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, auth_failures_per_s=0.5, auth_failure_burst=2) as kit:
        guess = {"Authorization": "Bearer tft_000000000000_" + "x" * 43}
        codes = [(await kit.http.get("/api/v1/rides", headers=guess)).status_code for _ in range(3)]
        assert codes == [401, 401, 429]
        third = await kit.http.get("/api/v1/rides", headers=guess)
        assert third.json()["message"] == (
            "too many refused credentials from 127.0.0.1; retry after 2 s"
        )
        assert third.headers["retry-after"] == "2"
        ok = await kit.http.get("/api/v1/rides", headers=kit.auth())
        assert ok.status_code == 200
