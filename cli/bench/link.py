"""``towfleet bench link``: how many robots one hub serves, as JSON.

``--transport mqtt`` measures the VDA 5050 bridge instead (``cli.bench.link_mqtt``);
``--transport both`` runs the two one after the other and prints both figures.

One process runs uvicorn with the link router on loopback (a temporary SQLite
token database) and N real ``AgentLinkClient``s, each streaming state at 5 Hz,
heartbeats, and one event every ``--event-period-s``. It reports the time to
connect the fleet, state frames received per second against the number sent,
event delivery latency (agent timestamp to ``on_event``), and lost or
duplicated events. Clients share the process with the hub, so the figures are
a lower bound for a hub on its own machine.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import socket
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import uvicorn
from fastapi import FastAPI

from cli.bench.link_mqtt import StaticRobot, bench_mqtt
from cli.bench.own_broker import OwnBrokerError, own_mosquitto
from cli.errors import CliError
from protocol.agent_link import (
    Event,
    Hello,
    State,
    Telemetry,
)
from robot_agent.link_client import AgentLinkClient
from server.db.session import Database
from server.link.hub import LinkHub, LinkSettings
from server.link.routes import router
from server.security import create_token


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=50, metavar="N", help="agents (default 50)")
    parser.add_argument("--seconds", type=float, default=5.0, help="measured run time (default 5)")
    parser.add_argument("--event-period-s", type=float, default=0.5, help="event every (0.5 s)")
    parser.add_argument(
        "--transport",
        choices=["ws", "mqtt", "both"],
        default="ws",
        help="ws: the WebSocket hub; mqtt: the VDA 5050 bridge on --broker; both: one after "
        "the other in the same run, the figures side by side",
    )
    parser.add_argument(
        "--broker", default="mqtt://127.0.0.1:1883", metavar="URL", help="MQTT broker (mqtt)"
    )
    parser.add_argument(
        "--own-broker",
        action="store_true",
        help="mqtt: start a Mosquitto of its own (set_tcp_nodelay, as docs/vda5050.md "
        "recommends) instead of using --broker",
    )
    parser.add_argument(
        "--vehicle-processes", type=int, default=1, metavar="K",
        help="mqtt: child processes the simulated vehicles are spread over (default 1)",
    )  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print JSON only (the default output)")
    parser.set_defaults(run=run)


class _Counting:
    """The bench's listener: counts frames, measures event latency, checks seq continuity."""

    def __init__(self) -> None:
        self.states = 0
        self.latencies_s: list[float] = []
        self.seqs: dict[str, list[int]] = {}

    async def on_connect(self, robot_id: str, hello: Hello) -> None:
        self.seqs.setdefault(robot_id, [])

    async def on_disconnect(self, robot_id: str) -> None:
        return None

    async def on_state(self, robot_id: str, state: State) -> None:
        self.states += 1

    async def on_event(self, robot_id: str, event: Event) -> None:
        self.latencies_s.append((datetime.now(UTC) - event.timestamp).total_seconds())
        self.seqs[robot_id].append(event.seq)

    async def on_telemetry(self, robot_id: str, telemetry: Telemetry) -> None:
        return None


async def _tokens(db: Database, n: int) -> list[str]:
    await db.migrate()
    async with db.write() as session:
        return [(await create_token(session, role="agent", robot_id=f"b{i}"))[1] for i in range(n)]


async def _emit_events(client: AgentLinkClient, period_s: float, stop: asyncio.Event) -> int:
    sent = 0
    while not stop.is_set():
        await client.send_event("arrived", order_id="bench", node_id=f"n{sent}")
        sent += 1
        await asyncio.sleep(period_s)
    return sent


async def _bench(args: argparse.Namespace, workdir: Path) -> dict[str, object]:
    db = Database(f"sqlite:///{workdir / 'bench.db'}")
    tokens = await _tokens(db, args.robots)
    listener = _Counting()
    app = FastAPI()
    app.include_router(router)
    app.state.link_hub = LinkHub(listener, db.read, settings=LinkSettings())
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off"))
    serving = asyncio.create_task(server.serve(sockets=[sock]))
    while not server.started:
        await asyncio.sleep(0.01)
    url = f"ws://127.0.0.1:{sock.getsockname()[1]}"
    clients = [AgentLinkClient(url, f"b{i}", t, StaticRobot(f"b{i}")) for i, t in enumerate(tokens)]
    t0 = time.perf_counter()
    runs = [asyncio.create_task(c.run()) for c in clients]
    await asyncio.gather(*(c.wait_connected(60.0) for c in clients))
    connect_s = time.perf_counter() - t0
    print(f"bench link: {args.robots} agents connected in {connect_s:.2f} s", file=sys.stderr)
    stop = asyncio.Event()
    states_before = listener.states
    emitters = [asyncio.create_task(_emit_events(c, args.event_period_s, stop)) for c in clients]
    await asyncio.sleep(args.seconds)
    stop.set()
    sent = sum(await asyncio.gather(*emitters))
    states = listener.states - states_before
    await asyncio.sleep(1.0)  # let the last events arrive
    for c in clients:
        await c.close()
    await asyncio.gather(*runs)
    server.should_exit = True
    await serving
    await db.dispose()
    delivered = sum(len(s) for s in listener.seqs.values())
    duplicated = sum(len(s) - len(set(s)) for s in listener.seqs.values())
    lat_ms = np.array(listener.latencies_s) * 1000.0
    return {
        "transport": "ws",
        "robots": args.robots,
        "connect_all_s": round(connect_s, 3),
        "states_per_s": round(states / args.seconds, 1),
        "states_per_s_sent": round(args.robots * 5.0, 1),
        "events_sent": sent,
        "events_delivered": delivered,
        "events_duplicated": duplicated,
        "event_latency_p50_ms": round(float(np.percentile(lat_ms, 50)), 2) if len(lat_ms) else None,
        "event_latency_p99_ms": round(float(np.percentile(lat_ms, 99)), 2) if len(lat_ms) else None,
    }


def run(args: argparse.Namespace) -> int:
    if args.robots < 1 or args.seconds <= 0 or args.event_period_s <= 0:
        raise CliError("--robots must be >= 1, --seconds and --event-period-s positive")
    if not 1 <= args.vehicle_processes <= args.robots:
        raise CliError(f"--vehicle-processes: {args.vehicle_processes} must be 1 to --robots")
    results: dict[str, object] = {}
    if args.transport in ("ws", "both"):
        with tempfile.TemporaryDirectory(prefix="towfleet-bench-link-") as tmp:
            results["websocket"] = asyncio.run(_bench(args, Path(tmp)))
    if args.transport in ("mqtt", "both"):
        results["mqtt"] = _bench_mqtt(args)
    only = next(iter(results.values())) if len(results) == 1 else results
    print(json.dumps(only))
    return 0


def _bench_mqtt(args: argparse.Namespace) -> dict[str, object]:
    with contextlib.ExitStack() as stack:
        try:
            own = stack.enter_context(own_mosquitto()) if args.own_broker else None
        except OwnBrokerError as exc:
            raise CliError(str(exc)) from None
        url = own.url if own is not None else args.broker
        try:
            figures = asyncio.run(bench_mqtt(robots=args.robots, seconds=args.seconds,
                                             broker_url=url, processes=args.vehicle_processes,
                                             broker_pid=own.pid if own is not None else None))  # fmt: skip
        except (RuntimeError, OSError) as exc:
            raise CliError(f"--broker {url}: {exc}") from exc
    figures["broker"] = "own mosquitto (set_tcp_nodelay true)" if args.own_broker else url
    return figures
