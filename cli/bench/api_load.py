"""Load generators for ``towfleet bench api``: closed loop (capacity) and open loop (latency).

Closed loop: ``concurrency`` clients each post the next ride as soon as the last
answer arrives; the throughput is the capacity, and by Little's law the latency is
then ``concurrency / throughput`` (50 clients at 500/s wait 100 ms on average), so
latency is not measured there. Open loop: the same clients post on a fixed
schedule adding up to ``rate_per_s``; each latency is counted from the scheduled
send time, so a server that falls behind shows its queue instead of hiding it.

The generator must cost far less than the server it measures, on the same two
cores. A general HTTP client (httpx) spends about 1.4 ms of CPU per request, more
than the dispatcher, and opening 50 of them takes the better part of a second: at
500 requests/s the bare baseline then showed a p99 of one second, all of it the
generator's. So each simulated client is one keep-alive HTTP/1.1 connection
(``Connection``) that writes prebuilt request bytes and reads a
``Content-Length`` response (about 0.05 ms), opened and warmed before any clock
starts.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import time
from dataclasses import dataclass
from urllib.parse import urlsplit

import numpy as np

from protocol.errors import TowFleetError


class LoadClientError(TowFleetError, RuntimeError):
    """The server answered something this minimal client does not read."""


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


class Connection:
    """One keep-alive HTTP/1.1 connection: a request out, a ``Content-Length`` answer in."""

    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._reader = reader
        self._writer = writer

    @classmethod
    async def open(cls, url: str) -> Connection:
        parts = urlsplit(url)
        if parts.scheme != "http" or parts.hostname is None or parts.port is None:
            raise LoadClientError(f"{url!r}: only http://HOST:PORT is supported")
        reader, writer = await asyncio.open_connection(parts.hostname, parts.port)
        return cls(reader, writer)

    async def send(self, request: bytes) -> int:
        """Write one whole request, read the answer; its status code."""
        self._writer.write(request)
        head = await self._reader.readuntil(b"\r\n\r\n")
        status = int(head[9:12])
        lower = head.lower()
        at = lower.find(b"\r\ncontent-length:")
        if at < 0:
            raise LoadClientError(f"answer without Content-Length: {head[:200]!r}")
        end = lower.index(b"\r\n", at + 2)
        await self._reader.readexactly(int(lower[at + 17 : end]))
        return status

    async def close(self) -> None:
        self._writer.close()
        with contextlib.suppress(ConnectionError):
            await self._writer.wait_closed()


class RideRequests:
    """The prebuilt bytes of ride request ``i`` (bodies cycle over ``pairs``)."""

    def __init__(self, url: str, headers: dict[str, str], pairs: list[tuple[str, str]]) -> None:
        host = urlsplit(url).netloc
        extra = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
        self._pairs = pairs
        self._head = f"POST /api/v1/rides HTTP/1.1\r\nHost: {host}\r\n{extra}"
        self._cache: dict[tuple[int, bool], bytes] = {}
        self.ready = f"GET /readyz HTTP/1.1\r\nHost: {host}\r\n\r\n".encode()

    def __getitem__(self, i: int) -> bytes:
        key = (i % len(self._pairs), i % 10 == 0)
        request = self._cache.get(key)
        if request is None:
            pickup, destination = self._pairs[key[0]]
            body = json.dumps(
                {
                    "pickup": pickup,
                    "destination": destination,
                    "priority": "urgent" if key[1] else "normal",
                }
            ).encode()
            head = (
                f"{self._head}Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
            )
            request = self._cache[key] = head.encode() + body
        return request


async def open_clients(url: str, count: int, requests: RideRequests) -> list[Connection]:
    """``count`` connections, each warmed by one ``/readyz``."""
    clients = [await Connection.open(url) for _ in range(count)]
    for client in clients:
        status = await client.send(requests.ready)
        if status != 200:
            raise LoadClientError(f"{url}/readyz answered {status}")
    return clients


async def closed_loop(
    clients: list[Connection], requests: RideRequests, *, count: int
) -> LoadResult:
    latencies: list[float] = []
    errors = 0
    next_index = iter(range(count))

    async def worker(client: Connection) -> None:
        nonlocal errors
        for i in next_index:
            start = time.perf_counter()
            status = await client.send(requests[i])
            latencies.append((time.perf_counter() - start) * 1e3)
            errors += status != 201

    start = time.perf_counter()
    await asyncio.gather(*(worker(c) for c in clients))
    return LoadResult(time.perf_counter() - start, np.array(latencies), errors)


async def open_loop(
    clients: list[Connection], requests: RideRequests, *, count: int, rate_per_s: float
) -> LoadResult:
    """Client w sends its k-th request at t0 + (w / n + k) * n / rate (evenly interleaved)."""
    n = len(clients)
    period_s = n / rate_per_s
    per_client = math.ceil(count / n)
    latencies: list[float] = []
    errors = 0
    t0 = time.perf_counter() + 0.05

    async def worker(w: int, client: Connection) -> None:
        nonlocal errors
        for k in range(per_client):
            i = w + k * n
            if i >= count:
                return
            due = t0 + (w / n + k) * period_s
            if (delay := due - time.perf_counter()) > 0:
                await asyncio.sleep(delay)
            status = await client.send(requests[i])
            latencies.append((time.perf_counter() - due) * 1e3)
            errors += status != 201

    await asyncio.gather(*(worker(w, c) for w, c in enumerate(clients)))
    return LoadResult(time.perf_counter() - t0, np.array(latencies), errors)
