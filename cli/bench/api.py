"""``towfleet bench api``: ride creations per second through the whole stack.

One command sets everything up: a migrated database (a temporary SQLite file, or
a fresh schema on ``--database-url``), the dispatcher served by uvicorn on
loopback in its own process, and 50 concurrent keep-alive clients in this process
posting rides with a staff token: capacity from a closed loop, latency from an
open loop at ``--rate`` (see ``cli.bench.api_load``). The baseline is a bare FastAPI
endpoint (same body model, no auth, no database) served the same way, so
``ratio_vs_baseline`` says how much of the framework's speed the service keeps.
Prints one JSON object; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import functools
import json
import os
import secrets
import subprocess
import sys
import tempfile
import time
from collections.abc import AsyncIterator, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
from fastapi import FastAPI

from cli.bench.api_load import (
    LoadClientError,
    LoadResult,
    RideRequests,
    closed_loop,
    open_clients,
    open_loop,
)
from cli.commands.serve import shown_url
from cli.errors import CliError
from cli.options import add_json, add_map
from protocol.hospital_map import HospitalMap, load_map
from server.db.session import Database, DatabaseUrlError
from server.schemas import RideCreate
from server.security import create_token
from server.services.floor_plan import FloorPlan

READY_TIMEOUT_S = 60.0  # [s] on a busy machine the server is slow to import and migrate


def baseline_app() -> FastAPI:
    """The bare endpoint the service is compared with: validate the body, answer 201."""
    app = FastAPI()
    counter = iter(range(1, 1 << 62))

    @app.post("/api/v1/rides", status_code=201)
    async def create_ride(body: RideCreate) -> dict[str, Any]:
        return {"id": str(next(counter)), "status": "queued", **body.model_dump()}

    @app.get("/readyz")
    async def ready() -> dict[str, str]:
        return {"status": "ready"}

    return app


def ride_pairs(hospital: HospitalMap, *, count: int = 8) -> list[tuple[str, str]]:
    """Pickup -> destination pairs the dispatcher accepts (towing route exists)."""
    floor = FloorPlan(hospital, transfer_cost_m=5.0)
    pickups = [s.name for s in hospital.stations if s.kind == "pickup"]
    goals = [s.name for s in hospital.stations if s.kind == "destination"]
    pairs = []
    for a in pickups:
        for b in goals:
            with contextlib.suppress(Exception):
                floor.route(a, b, mode="towing")
                pairs.append((a, b))
            if len(pairs) >= count:
                return pairs
    if not pairs:
        raise CliError(f"map {hospital.name!r} has no pickup -> destination route to ride")
    return pairs


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def _serve(args: list[str], env: dict[str, str]) -> Iterator[subprocess.Popen[bytes]]:
    proc = subprocess.Popen(
        [sys.executable, *args],
        env={**os.environ, **env},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        yield proc
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


async def _wait_ready(url: str, proc: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + READY_TIMEOUT_S
    async with httpx.AsyncClient() as client:
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                err = (proc.stderr.read() if proc.stderr else b"").decode(errors="replace")
                raise CliError(f"the server exited at start: {err.strip().splitlines()[-1:]}")
            with contextlib.suppress(httpx.HTTPError):
                if (await client.get(f"{url}/readyz")).status_code == 200:
                    return
            await asyncio.sleep(0.1)
    raise CliError(f"the server at {url} was not ready within {READY_TIMEOUT_S:g} s")


@contextlib.asynccontextmanager
async def _database(url: str | None) -> AsyncIterator[tuple[str, str | None, str]]:
    """(url, schema, staff token) of a fresh migrated database; removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="towfleet-bench-") as tmp:
        target = url or f"sqlite:///{Path(tmp) / 'bench.db'}"
        schema = f"towfleet_bench_{secrets.token_hex(4)}" if target.startswith("postgres") else None
        try:
            db = Database(target, schema=schema)
        except DatabaseUrlError as exc:
            raise CliError(f"--database-url: {exc}") from None
        try:
            await db.migrate()
            async with db.write() as session:
                _, token = await create_token(session, role="staff", label="bench")
        except CliError:
            raise
        except Exception as exc:
            raise CliError(f"database {shown_url(target)}: {str(exc).splitlines()[0]}") from None
        try:
            yield target, schema, token
        finally:
            if schema is not None:
                from sqlalchemy import text

                async with db.engine.begin() as conn:
                    await conn.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
            await db.dispose()


def _cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of a process so far (Linux /proc; None elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@dataclass(frozen=True)
class Measured:
    capacity: LoadResult
    at_rate: LoadResult
    server_cpu_ms: float | None  # per request, closed loop (requests arrive in bursts)
    server_cpu_at_rate_ms: float | None  # per request, open loop (spread out: small batches)
    client_cpu_ms: float


async def _measure(
    url: str, token: str | None, proc: subprocess.Popen[bytes], args: argparse.Namespace, what: str
) -> Measured:
    """Warm up, then capacity (closed loop) and latency at ``--rate`` (open loop)."""
    await _wait_ready(url, proc)
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    n, requests = args.concurrency, RideRequests(url, headers, args.pairs)
    say = functools.partial(print, file=sys.stderr)
    say(f"bench api: {what}: warming up ({args.warmup} requests)")
    clients = await open_clients(url, n, requests)
    try:
        await closed_loop(clients, requests, count=args.warmup)
        say(f"bench api: {what}: capacity, {args.requests} requests from {n} clients")
        cpu_before, client_before = _cpu_s(proc.pid), time.process_time()
        capacity = await closed_loop(clients, requests, count=args.requests)
        cpu_after, client_after = _cpu_s(proc.pid), time.process_time()
        say(f"bench api: {what}: latency at {args.rate:g} rides/s, {args.requests} requests")
        rate_before = _cpu_s(proc.pid)
        at_rate = await open_loop(clients, requests, count=args.requests, rate_per_s=args.rate)
        rate_after = _cpu_s(proc.pid)
    except (LoadClientError, OSError, asyncio.IncompleteReadError) as exc:
        raise CliError(f"bench api: {what} at {url}: {exc}") from None
    finally:
        for client in clients:
            await client.close()
    return Measured(
        capacity,
        at_rate,
        _per_request_ms(cpu_before, cpu_after, args.requests),
        _per_request_ms(rate_before, rate_after, args.requests),
        (client_after - client_before) / args.requests * 1e3,
    )


def _per_request_ms(before: float | None, after: float | None, requests: int) -> float | None:
    return None if before is None or after is None else (after - before) / requests * 1e3


async def _bench(args: argparse.Namespace, hospital_path: Path) -> dict[str, Any]:
    async with _database(args.database_url) as (db_url, schema, token):
        port = _free_port()
        env = {
            "TOWFLEET_DATABASE_URL": db_url,
            "TOWFLEET_MAP": str(hospital_path),
            "TOWFLEET_ACCESS_LOG": "false",
            "TOWFLEET_LOG_LEVEL": "warning",
            # One staff token posts every ride, at capacity: far over a credential's
            # limit. A limit no run reaches keeps the limiter's cost in the figures.
            "TOWFLEET_RATE_LIMIT_PER_S": "1e9",
            "TOWFLEET_RATE_LIMIT_BURST": "1000000000",
            **({"TOWFLEET_DATABASE_SCHEMA": schema} if schema else {}),
        }
        with _serve(["-m", "cli.main", "serve", "--port", str(port)], env) as proc:
            service = await _measure(f"http://127.0.0.1:{port}", token, proc, args, "dispatcher")
    port = _free_port()
    baseline_cmd = [
        "-m",
        "uvicorn",
        "cli.bench.api:baseline_app",
        "--factory",
        "--port",
        str(port),
        "--log-level",
        "warning",
        "--no-access-log",
    ]
    with _serve(baseline_cmd, {}) as proc:
        baseline = await _measure(f"http://127.0.0.1:{port}", None, proc, args, "baseline")
    return _report(args, db_url, service, baseline)


def _report(
    args: argparse.Namespace, db_url: str, service: Measured, baseline: Measured
) -> dict[str, Any]:
    def ms(x: float | None) -> float | None:
        return None if x is None else round(x, 3)

    return {
        "rides_per_s": round(service.capacity.per_s, 1),
        "p50_ms": ms(service.at_rate.percentile_ms(50)),
        "p99_ms": ms(service.at_rate.percentile_ms(99)),
        "latency_rate_per_s": args.rate,
        "achieved_rate_per_s": round(service.at_rate.per_s, 1),
        "baseline_rps": round(baseline.capacity.per_s, 1),
        "baseline_p99_ms": ms(baseline.at_rate.percentile_ms(99)),
        "ratio_vs_baseline": round(service.capacity.per_s / baseline.capacity.per_s, 3),
        "server_cpu_ms_per_ride": ms(service.server_cpu_ms),
        "server_cpu_ms_per_ride_at_rate": ms(service.server_cpu_at_rate_ms),
        "baseline_server_cpu_ms": ms(baseline.server_cpu_ms),
        "client_cpu_ms_per_request": ms(service.client_cpu_ms),
        "database": "postgresql" if db_url.startswith("postgres") else "sqlite",
        "concurrency": args.concurrency,
        "requests": args.requests,
        "errors": service.capacity.errors + service.at_rate.errors,
        "cpu_count": os.cpu_count(),
    }


def configure(parser: argparse.ArgumentParser) -> None:
    add_json(parser, what="the result (the default output)")
    parser.add_argument(
        "--database-url", metavar="URL", help="run on this database (a fresh schema on PostgreSQL)"
    )
    add_map(parser)
    parser.add_argument("--requests", metavar="N", type=int, default=4000, help="requests per run")
    parser.add_argument(
        "--warmup", metavar="N", type=int, default=500, help="requests before measuring"
    )
    parser.add_argument(
        "--concurrency", metavar="N", type=int, default=50, help="concurrent clients"
    )
    parser.add_argument(
        "--rate",
        metavar="PER_S",
        type=float,
        default=500.0,
        help="offered rides/s for the latency run (open loop)",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.requests < 1 or args.concurrency < 1 or args.warmup < 0 or args.rate <= 0:
        raise CliError(
            "--requests and --concurrency must be at least 1, --warmup at least 0, --rate > 0"
        )
    hospital = load_map(args.map)
    args.pairs = ride_pairs(hospital)
    result = asyncio.run(_bench(args, args.map.resolve()))
    print(json.dumps(result))
    return 0
