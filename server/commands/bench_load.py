"""Load generators for ``towfleet bench api``: closed loop (capacity) and open loop (latency).

Closed loop: ``concurrency`` clients each post the next ride as soon as the last
answer arrives; the throughput is the capacity, and by Little's law the latency is
then ``concurrency / throughput`` (50 clients at 500/s wait 100 ms on average), so
latency is not measured there. Open loop: the same clients post on a fixed
schedule adding up to ``rate_per_s``; each latency is counted from the scheduled
send time, so a server that falls behind shows its queue instead of hiding it.

Each simulated client has its own keep-alive connection (its own httpx client):
one shared pool of 50 connections costs the load generator more CPU than the
server spends on a request.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass

import httpx
import numpy as np


@dataclass(frozen=True)
class LoadResult:
    wall_s: float
    latencies_ms: np.ndarray
    errors: int

    @property
    def per_s(self) -> float:
        return len(self.latencies_ms) / self.wall_s

    def percentile_ms(self, q: float) -> float:
        return float(np.percentile(self.latencies_ms, q))


def _body(pairs: list[tuple[str, str]], i: int) -> dict[str, str]:
    pickup, destination = pairs[i % len(pairs)]
    return {
        "pickup": pickup,
        "destination": destination,
        "priority": "urgent" if i % 10 == 0 else "normal",
    }


def _client(url: str) -> httpx.AsyncClient:
    limits = httpx.Limits(max_connections=1, max_keepalive_connections=1)
    return httpx.AsyncClient(base_url=url, limits=limits, timeout=30.0)


async def closed_loop(
    url: str,
    headers: dict[str, str],
    pairs: list[tuple[str, str]],
    *,
    requests: int,
    concurrency: int,
) -> LoadResult:
    latencies: list[float] = []
    errors = 0
    next_index = iter(range(requests))

    async def worker() -> None:
        nonlocal errors
        async with _client(url) as client:
            for i in next_index:
                start = time.perf_counter()
                r = await client.post("/api/v1/rides", json=_body(pairs, i), headers=headers)
                latencies.append((time.perf_counter() - start) * 1e3)
                errors += r.status_code != 201

    start = time.perf_counter()
    await asyncio.gather(*(worker() for _ in range(concurrency)))
    return LoadResult(time.perf_counter() - start, np.array(latencies), errors)


async def open_loop(
    url: str,
    headers: dict[str, str],
    pairs: list[tuple[str, str]],
    *,
    requests: int,
    concurrency: int,
    rate_per_s: float,
) -> LoadResult:
    """Client w sends its k-th request at t0 + (w / n + k) * n / rate (evenly interleaved)."""
    period_s = concurrency / rate_per_s
    per_client = math.ceil(requests / concurrency)
    latencies: list[float] = []
    errors = 0
    t0 = time.perf_counter() + 0.1

    async def worker(w: int) -> None:
        nonlocal errors
        async with _client(url) as client:
            for k in range(per_client):
                i = w + k * concurrency
                if i >= requests:
                    return
                due = t0 + (w / concurrency + k) * period_s
                if (delay := due - time.perf_counter()) > 0:
                    await asyncio.sleep(delay)
                r = await client.post("/api/v1/rides", json=_body(pairs, i), headers=headers)
                latencies.append((time.perf_counter() - due) * 1e3)
                errors += r.status_code != 201

    await asyncio.gather(*(worker(w) for w in range(concurrency)))
    return LoadResult(time.perf_counter() - t0, np.array(latencies), errors)
