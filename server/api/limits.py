"""Request rate limits: one token bucket per key (a credential, or a client address).

A bucket holds at most ``burst`` tokens and refills at ``rate_per_s``; a request
takes one token. With ``b`` tokens left at time ``t0``, at ``t``::

    b(t) = min(burst, b(t0) + rate_per_s * (t - t0))

and a request finding ``b(t) < 1`` is refused for ``(1 - b(t)) / rate_per_s``
seconds, the ``Retry-After`` it is told. The buckets live in the process: each
dispatcher process limits what it serves.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from server.settings import Settings


@dataclass(slots=True)
class _Bucket:
    tokens: float
    at_s: float


class RateLimiter:
    """Token buckets per key; ``take(key)`` is 0.0 when admitted, else the seconds to wait."""

    def __init__(
        self,
        *,
        rate_per_s: float,
        burst: int,
        max_keys: int = 10_000,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.rate_per_s = rate_per_s
        self.burst = burst
        self.max_keys = max_keys
        self._clock = clock
        self._buckets: dict[str, _Bucket] = {}

    @property
    def enabled(self) -> bool:
        return self.rate_per_s > 0

    def wait_s(self, key: str) -> float:
        """Seconds until ``key`` may make a request (0.0: now), without taking a token."""
        bucket = self._buckets.get(key) if self.enabled else None
        if bucket is None:
            return 0.0  # never seen, or forgotten once full: a full bucket
        self._refill(bucket)
        return 0.0 if bucket.tokens >= 1 else (1 - bucket.tokens) / self.rate_per_s

    def take(self, key: str) -> float:
        """Take a token for a request of ``key``: 0.0 when admitted, else the wait [s]."""
        if not self.enabled:
            return 0.0
        bucket = self._buckets.get(key)
        if bucket is None:
            if len(self._buckets) >= self.max_keys:
                self._forget_full()
            bucket = self._buckets[key] = _Bucket(float(self.burst), self._clock())
        self._refill(bucket)
        if bucket.tokens < 1:
            return (1 - bucket.tokens) / self.rate_per_s
        bucket.tokens -= 1
        return 0.0

    def _refill(self, bucket: _Bucket) -> None:
        now = self._clock()
        bucket.tokens = min(self.burst, bucket.tokens + self.rate_per_s * (now - bucket.at_s))
        bucket.at_s = now

    def _forget_full(self) -> None:
        # Forgetting a bucket refills it. Keep the emptiest half, the keys being limited
        # now, so that a scan of new keys cannot free a key that is over its rate.
        for bucket in self._buckets.values():
            self._refill(bucket)
        emptiest = sorted(self._buckets.items(), key=lambda item: item[1].tokens)
        self._buckets = dict(emptiest[: self.max_keys // 2])


@dataclass(frozen=True, slots=True)
class RequestLimits:
    """The app's two limits: requests per credential, refused credentials per address."""

    per_credential: RateLimiter
    auth_failures: RateLimiter

    @classmethod
    def from_settings(cls, settings: Settings) -> RequestLimits:
        return cls(
            per_credential=RateLimiter(
                rate_per_s=settings.rate_limit_per_s, burst=settings.rate_limit_burst
            ),
            auth_failures=RateLimiter(
                rate_per_s=settings.auth_failures_per_s, burst=settings.auth_failure_burst
            ),
        )


def retry_after(wait_s: float) -> str:
    """``Retry-After`` is whole seconds (RFC 9110); round up so a retry is admitted."""
    return str(max(1, math.ceil(wait_s)))
