"""``towfleet demo``: dispatcher, N simulated robots and the dashboard, one command.

Prints the dashboard and API addresses, the demo's sign-in accounts (a staff
member and an admin, with passwords new on every start) and a staff token on
stdout, progress on stderr, each process's output in ``DATA_DIR/logs/``. Ctrl-C (or SIGTERM) stops
everything in order and leaves the SQLite database in ``DATA_DIR`` consistent.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import socket
import sys
from pathlib import Path
from types import FrameType

from cli.errors import CliError
from cli.options import add_map, add_population, add_seed
from harness.demo.auto_rides import AutoRides
from harness.demo.stack import DemoError, DemoPlan, DemoStack, DemoTokens, provision_tokens
from protocol.hospital_map import HospitalMap, load_map
from web.client import DispatcherClient

MAX_ROBOTS = 20


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--robots", type=int, default=3, help="simulated robots (default %(default)s)"
    )
    parser.add_argument(
        "--data-dir",
        type=Path,
        default=Path("data/demo"),
        help="database and logs (default %(default)s)",
    )
    parser.add_argument(
        "--api-port", type=int, default=8000, help="dispatcher port (default %(default)s)"
    )
    parser.add_argument(
        "--dashboard-port", type=int, default=8080, help="dashboard port (default %(default)s)"
    )
    parser.add_argument(
        "--auto-rides", action="store_true", help="request seeded rides now and then"
    )
    add_map(parser)
    parser.add_argument("--host", default="127.0.0.1", help="address everything listens on")
    add_seed(parser, what="seed of the robots' worlds and the auto rides")
    parser.add_argument(
        "--camera-hz", type=float, default=15.0, help="agents' camera rate (default %(default)s)"
    )
    parser.add_argument(
        "--transport",
        choices=["ws", "mqtt", "mixed"],
        default="ws",
        help="robots' link: ws (TowFleet's WebSocket), mqtt (VDA 5050 on --broker), or mixed "
        "(every second robot on MQTT)",
    )
    parser.add_argument(
        "--broker", default="mqtt://127.0.0.1:1883", metavar="URL", help="MQTT broker (mqtt, mixed)"
    )
    add_population(parser)
    parser.set_defaults(run=run)


def _port_free(host: str, port: int) -> bool:
    with socket.socket() as probe:
        try:
            probe.bind((host, port))
        except OSError:
            return False
    return True


def _free_port(host: str) -> int:
    with socket.socket() as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


def check_args(args: argparse.Namespace) -> tuple[DemoPlan, HospitalMap]:
    """The plan, or ``CliError`` naming the flag that cannot work."""
    if not 1 <= args.robots <= MAX_ROBOTS:
        raise CliError(f"--robots must be 1..{MAX_ROBOTS}, got {args.robots}")
    if args.camera_hz <= 0:
        raise CliError(f"--camera-hz must be positive, got {args.camera_hz}")
    for flag, port in (("--api-port", args.api_port), ("--dashboard-port", args.dashboard_port)):
        if not 1 <= port <= 65535:
            raise CliError(f"{flag} must be 1..65535, got {port}")
        if not _port_free(args.host, port):
            raise CliError(f"{flag} {port}: the port is in use on {args.host}")
    if args.api_port == args.dashboard_port:
        raise CliError("--api-port and --dashboard-port must differ")
    if args.people < 0 or args.obstacles < 0:
        raise CliError("--people, --obstacles: counts must be >= 0")
    hmap = load_map(args.map)
    try:
        args.data_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"--data-dir {args.data_dir}: {exc.strerror}") from None
    plan = DemoPlan(
        robots=args.robots,
        data_dir=args.data_dir,
        map_path=args.map.resolve(),
        api_port=args.api_port,
        dashboard_port=args.dashboard_port,
        host=args.host,
        seed=args.seed,
        camera_hz=args.camera_hz,
        transport=args.transport,
        broker_url=args.broker,
        people=args.people,
        obstacles=args.obstacles,
        floor_port=_free_port(args.host),
    )
    return plan, hmap


def _progress(message: str) -> None:
    print(f"towfleet demo: {message}", file=sys.stderr, flush=True)


def banner(plan: DemoPlan, hmap: HospitalMap, tokens: DemoTokens) -> str:
    return "\n".join(
        [
            f"TowFleet demo: {plan.robots} robots on {hmap.name}",
            f"  dashboard    {plan.dashboard_url}",
            f"  API          {plan.api_url}  (OpenAPI: {plan.api_url}/docs)",
            *(f"  sign in      {a.username} / {a.password}  ({a.role})" for a in tokens.accounts),
            f"  staff token  {tokens.staff}",
            f'  try          curl -H "Authorization: Bearer {tokens.staff}" {plan.api_url}/api/v1/robots',
            f"  logs         {plan.data_dir / 'logs'}",
            "Ctrl-C stops everything.",
        ]
    )


async def watch(
    stack: DemoStack, plan: DemoPlan, hmap: HospitalMap, tokens: DemoTokens, *, auto: bool
) -> None:
    """Until interrupted; the dispatcher, the dashboard or the robots' floor exiting ends
    the demo (the floor holds every robot)."""
    client = DispatcherClient(plan.api_url, token=tokens.staff)
    rides = AutoRides(client, hmap, robots=plan.robots, seed=plan.seed, report=_progress)
    task = asyncio.create_task(rides.run()) if auto else None
    try:
        while True:
            for child in stack.dead_children():
                raise DemoError(f"{child.name} exited (status {child.process.returncode}); "
                                f"see {child.log_path}\n{child.last_lines()}")  # fmt: skip
            await asyncio.sleep(0.5)
    finally:
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        await client.aclose()


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt  # SIGINT and SIGTERM (docker stop, kill) stop the demo alike


def run(args: argparse.Namespace) -> int:
    plan, hmap = check_args(args)
    # explicit: a demo started in the background inherits SIGINT ignored
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    _progress(f"creating tokens in {plan.database_url}")
    try:
        tokens = provision_tokens(plan)
    except DemoError as exc:
        raise CliError(str(exc)) from None
    stack = DemoStack(plan, hmap, progress=_progress)
    status = 0
    try:
        stack.start(tokens)
        print(banner(plan, hmap, tokens), flush=True)
        asyncio.run(watch(stack, plan, hmap, tokens, auto=args.auto_rides))
    except KeyboardInterrupt:
        _progress("stopping")
    except DemoError as exc:
        _progress(f"error: {exc}")
        status = 1
    finally:
        # a second Ctrl-C must not cut the ordered shutdown short and orphan children
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        stack.stop()
    _progress(f"stopped; the database is {plan.data_dir / 'towfleet.db'}")
    return status
